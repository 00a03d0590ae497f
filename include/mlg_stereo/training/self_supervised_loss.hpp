// The self-supervised objective for real pairs without ground truth (Monodepth's stereo losses, after Godard
// et al. 2017): each view is rebuilt from the other through the predicted disparity and compared with
// 0.85 (1 - SSIM) / 2 + 0.15 L1; an edge-aware smoothness term keeps textureless areas flat; a left-right
// term asks the two views' disparities to agree. Pixels whose match leaves the image, or whose two
// disparities disagree by more than `occlusion_tolerance` px (occlusions, detached), are left out of the
// photometric term.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/training/sequence_loss.hpp"

namespace mlg_stereo {

struct SelfSupervisedLossOptions {
  double weight = 40;          // of the whole term against the supervised loss (px units)
  double ssim_share = 0.85;    // of the photometric error; the rest is L1
  double smoothness = 0.01;    // on disparity divided by its mean
  double left_right = 0.02;    // per px of disagreement
  double occlusion_tolerance = 2.0;
};

struct SelfSupervisedLoss {
  torch::Tensor total;        // scalar, differentiable (weight applied)
  torch::Tensor photometric;  // scalar, detached: of the last prediction, both views
  torch::Tensor left_right;   // scalar, detached: mean |d_L - d_R(x - d_L)| of the last prediction, px
};

// Samples source [B, C, H, W] at (x - shift, y), shift [B, 1, H, W] in px, bilinear along the row; `inside`
// (if given) receives 1 where x - shift lies within the image.
torch::Tensor sample_along_rows(const torch::Tensor& source, const torch::Tensor& shift, torch::Tensor* inside = nullptr);

// Per pixel [B, 1, H, W]: ssim_share * (1 - SSIM) / 2 + (1 - ssim_share) * |a - b|, channels averaged, on
// images scaled to [0, 1] (SSIM over 3x3 windows).
torch::Tensor photometric_error(const torch::Tensor& a, const torch::Tensor& b, double ssim_share);

// left, right: [B, 3, H, W] in [0, 255]. left_predictions: the left view's disparities, one [B, 1, H, W]
// tensor per prediction (initial, then each iteration, weighted as the sequence loss weights them);
// right_predictions: the right view's (x_r + d = x_l), same count. Throws std::invalid_argument on mismatch.
SelfSupervisedLoss self_supervised_loss(const torch::Tensor& left, const torch::Tensor& right,
                                        const std::vector<torch::Tensor>& left_predictions,
                                        const std::vector<torch::Tensor>& right_predictions,
                                        const SelfSupervisedLossOptions& options,
                                        const SequenceLossOptions& weights);

}  // namespace mlg_stereo
