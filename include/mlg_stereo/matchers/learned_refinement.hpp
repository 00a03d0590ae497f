// The learned full-resolution refinement (network/full_resolution_refinement.hpp) on OpenCV images, and its
// stage in the list after matching (matchers/disparity_stages.hpp), 'learned_refinement'.
#pragma once

#include <memory>

#include <opencv2/core.hpp>

#include "mlg_stereo/matchers/disparity_stages.hpp"

#include "mlg_stereo/network/full_resolution_refinement.hpp"

namespace mlg_stereo {

// grey_left, grey_right: CV_8UC1 of one size; disparity: CV_32FC1 of that size, px, NaN = no estimate; sgbm:
// SGBM's disparity there (CV_32FC1, NaN = no answer) or empty (none ran), read where the refinement takes it
// (its options' sgbm_input). Returns the disparity plus the refinement's residual (NaN kept where the input is
// NaN), computed on the device the refinement's weights are on. Throws std::invalid_argument naming the
// argument that is wrong.
cv::Mat apply_learned_refinement(FullResolutionRefinement& refinement, const cv::Mat& grey_left,
                                 const cv::Mat& grey_right, const cv::Mat& disparity, const cv::Mat& sgbm = {});

// The stage: options.learned_refinement switches it; runs on the device the refinement's weights are on; reads
// the fusion's SGBM disparity (StageFrame::sgbm) where the refinement takes it.
std::shared_ptr<DisparityStage> learned_refinement_stage(FullResolutionRefinement refinement);

// The refinement's inputs from OpenCV images, on the CPU; shared by the stage and its trainer so that both see
// the same values. grey: CV_8UC1 -> 1 x 1 x H x W float in [0, 1].
torch::Tensor unit_grey_tensor(const cv::Mat& grey);
// disparity: CV_32FC1 px -> 1 x 1 x H x W float, NaN (no estimate) kept.
torch::Tensor disparity_tensor(const cv::Mat& disparity);
// NaN -> 0: the refinement's input must be finite.
torch::Tensor finite_or_zero(const torch::Tensor& disparity);

}  // namespace mlg_stereo
