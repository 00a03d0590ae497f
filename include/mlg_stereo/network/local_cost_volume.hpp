// The local branch of the LGCV (architecture.md 3.3, "following IGEV"): GWC -> corr_stem -> feature
// attention from f_{l,1} -> hourglass -> geometry encoding volume GEV.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/basic_conv3d.hpp"
#include "mlg_stereo/network/feature_attention.hpp"
#include "mlg_stereo/network/hourglass.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class LocalCostVolumeImpl : public torch::nn::Module {
 public:
  explicit LocalCostVolumeImpl(const ModelConfig& config);
  // gwc: B x G x D4 x H4 x W4 (D4, H4, W4 multiples of 8); left: the 4 left feature levels.
  // Returns GEV, B x G x D4 x H4 x W4.
  torch::Tensor forward(const torch::Tensor& gwc, const std::vector<torch::Tensor>& left);

  BasicConv3d corr_stem{nullptr};             // Conv3d G -> G + BN3d + LeakyReLU
  FeatureAttention feature_att{nullptr};      // from f_{l,1}
  Hourglass hourglass{nullptr};
};
TORCH_MODULE(LocalCostVolume);

}  // namespace mlg_stereo
