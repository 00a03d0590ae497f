// Training for streams: what a previous frame's result looks like to the network's warm start
// (RunSettings::initial_disparity), made from the ground truth: shifted as the camera moved, blurred as a
// coarse estimate is, noisy, with holes. The network then learns to refine from such a start instead of
// drifting when it iterates on its own previous output.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

struct WarmStartAugmentation {
  double probability = 0;  // share of training batches that start warm; 0 = never (every start is d0)
  int64_t max_shift = 8;   // px, each axis, per sample
  int64_t max_blur = 7;    // box kernel size, odd, 1 = none
  double noise_px = 0.5;   // standard deviation
  double hole_fraction = 0.2;  // share of 8x8 cells without a value
};

// disparity, valid: B x 1 x H x W (valid > 0.5 where the ground truth holds). Returns B x 1 x H x W in px with
// NaN where the "previous frame" has no value. Deterministic for a given generator state.
torch::Tensor previous_frame_like(const torch::Tensor& disparity, const torch::Tensor& valid,
                                  const WarmStartAugmentation& options, at::Generator& generator);

}  // namespace mlg_stereo
