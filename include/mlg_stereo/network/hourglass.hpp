// IGEV's 3-D hourglass that turns the attention-gated GWC volume into the geometry encoding volume GEV
// (architecture.md 3.3 table). Submodule names follow IGEV (conv1..3, conv3_up.., agg_0/1, feature_att_*).
#pragma once

#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/basic_conv3d.hpp"
#include "mlg_stereo/network/feature_attention.hpp"

namespace mlg_stereo {

class HourglassImpl : public torch::nn::Module {
 public:
  // channels: G (volume in and out); feature_channels: dim of the left features at every level.
  HourglassImpl(int64_t channels, int64_t feature_channels);
  // volume: B x G x D x H x W (D, H, W multiples of 8); left: features at 1/4, 1/8, 1/16, 1/32 (only the
  // last three are used). Returns B x G x D x H x W.
  torch::Tensor forward(const torch::Tensor& volume, const std::vector<torch::Tensor>& left);

  torch::nn::Sequential conv1{nullptr}, conv2{nullptr}, conv3{nullptr};  // stride-2 stages: 2G, 4G, 6G
  BasicConv3d conv3_up{nullptr}, conv2_up{nullptr}, conv1_up{nullptr};
  torch::nn::Sequential agg_0{nullptr}, agg_1{nullptr};
  FeatureAttention feature_att_8{nullptr}, feature_att_16{nullptr}, feature_att_32{nullptr};
  FeatureAttention feature_att_up_16{nullptr}, feature_att_up_8{nullptr};
};
TORCH_MODULE(Hourglass);

}  // namespace mlg_stereo
