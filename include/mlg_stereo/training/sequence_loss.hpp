// The training objective of architecture.md section 6: smooth-L1 on the upsampled initial disparity plus the
// gamma-weighted L1 over the iterations, both averaged over valid pixels.
#pragma once

#include <vector>

#include <torch/torch.h>

namespace mlg_stereo {

struct SequenceLossOptions {
  double gamma = 0.9;
  // false (default): IGEV/Selective-IGEV code, gamma' = gamma^(15 / (N - 1)), so the weights do not depend on
  // the iteration count N. true: the papers' literal gamma^(N - n).
  bool literal_gamma = false;
  double max_disparity = 192;  // ground truth at or above this is masked out (max_disp_train)
};

struct SequenceLoss {
  torch::Tensor total;      // scalar, differentiable; zero (no graph) when no pixel is valid
  torch::Tensor initial;    // scalar, detached: L_init
  torch::Tensor iterative;  // scalar, detached: L_iter
  torch::Tensor epe;        // scalar, detached: mean |d_N - gt| over valid pixels
  int64_t valid_pixels = 0;
};

// Weight of iteration n (0-based) of N.
double iteration_weight(int64_t n, int64_t count, const SequenceLossOptions& options);

// initial, each iteration, ground_truth: B x 1 x H x W (or any equal shapes); valid: same shape, >= 0.5 valid.
// Throws std::invalid_argument on mismatched shapes or no iterations.
SequenceLoss sequence_loss(const torch::Tensor& initial, const std::vector<torch::Tensor>& iterations,
                           const torch::Tensor& ground_truth, const torch::Tensor& valid,
                           const SequenceLossOptions& options = {});

}  // namespace mlg_stereo
