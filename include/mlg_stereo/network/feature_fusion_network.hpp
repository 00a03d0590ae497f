// The MGFN's fusion network (architecture.md 2.6, DepthPro style): project the ViT outputs to Df, resample
// them to 1/4..1/32, merge patch and global branches per level, then fuse top-down with residual conv units.
#pragma once

#include <array>
#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

struct VitFeatures {
  torch::Tensor window_middle, window_last;  // full-resolution windows merged: B x D x H16 x W16
  torch::Tensor half_middle, half_last;      // half-resolution windows merged: B x D x H32 x W32
  std::array<torch::Tensor, 4> full_image;   // full-image encoder levels: B x D x H16 x W16
};

// RCU(x) = x + conv3x3(relu(conv3x3(relu(x)))), biased, unnormalised.
class ResidualConvUnitImpl : public torch::nn::Module {
 public:
  explicit ResidualConvUnitImpl(int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
};
TORCH_MODULE(ResidualConvUnit);

class FeatureFusionNetworkImpl : public torch::nn::Module {
 public:
  FeatureFusionNetworkImpl(int64_t vit_dim, int64_t fusion_dim);
  // Returns F1..F4: B x Df x H/s x W/s for s = 4, 8, 16, 32.
  std::vector<torch::Tensor> forward(const VitFeatures& features);

 private:
  std::vector<torch::Tensor> reassemble(const VitFeatures& features);  // M1..M4

  torch::nn::ModuleList patch_branch{nullptr}, global_branch{nullptr}, merge{nullptr};
  torch::nn::ModuleList rcu_a{nullptr}, rcu_b{nullptr}, upsample{nullptr}, out_conv{nullptr};
};
TORCH_MODULE(FeatureFusionNetwork);

}  // namespace mlg_stereo
