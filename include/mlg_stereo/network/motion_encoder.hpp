// LGRU motion encoder (architecture.md 5.2 step 5): IGEV's BasicMotionEncoder with the correlation input
// widened to the guidance output plus the raw lookup, [E_k, L_k].
#pragma once

#include <cstdint>

#include <torch/torch.h>

#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class MotionEncoderImpl : public torch::nn::Module {
 public:
  // Widths: config.motion_branch_dim for the correlation and disparity paths (IGEV: 64), config.motion_dim
  // out (IGEV: 128 = 127 features + the disparity itself).
  explicit MotionEncoderImpl(const ModelConfig& config);

  // guidance E: B x Cq x H x W, lookup L: B x lookup_channels x H x W, disparity: B x 1 x H x W
  // -> B x motion_dim x H x W, the last channel being the disparity.
  torch::Tensor forward(const torch::Tensor& guidance, const torch::Tensor& lookup, const torch::Tensor& disparity);

 private:
  torch::nn::Conv2d convc1_{nullptr};
  torch::nn::Conv2d convc2_{nullptr};
  torch::nn::Conv2d convd1_{nullptr};
  torch::nn::Conv2d convd2_{nullptr};
  torch::nn::Conv2d conv_{nullptr};
};
TORCH_MODULE(MotionEncoder);

}  // namespace mlg_stereo
