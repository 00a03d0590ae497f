// The learned full-resolution refinement (network/full_resolution_refinement.hpp) on OpenCV images: the mlg
// backend's last stage, and what `bench` times as the stage 'learned_refinement'.
#pragma once

#include <opencv2/core.hpp>

#include "mlg_stereo/network/full_resolution_refinement.hpp"

namespace mlg_stereo {

// grey_left, grey_right: CV_8UC1 of one size; disparity: CV_32FC1 of that size, px, NaN = no estimate. Returns
// the disparity plus the refinement's residual (NaN kept where the input is NaN), computed on the device the
// refinement's weights are on. Throws std::invalid_argument naming the argument that is wrong.
cv::Mat apply_learned_refinement(FullResolutionRefinement& refinement, const cv::Mat& grey_left,
                                 const cv::Mat& grey_right, const cv::Mat& disparity);

}  // namespace mlg_stereo
