#include "mlg_stereo/network/feature_attention.hpp"

namespace mlg_stereo {

FeatureAttentionImpl::FeatureAttentionImpl(int64_t volume_channels, int64_t feature_channels) {
  const auto mid = feature_channels / 2;
  reduce = register_module("reduce", torch::nn::Conv2d(torch::nn::Conv2dOptions(feature_channels, mid, 1).bias(false)));
  bn = register_module("bn", torch::nn::BatchNorm2d(mid));
  project = register_module("project", torch::nn::Conv2d(torch::nn::Conv2dOptions(mid, volume_channels, 1)));
}

torch::Tensor FeatureAttentionImpl::forward(const torch::Tensor& volume, const torch::Tensor& feature) {
  TORCH_CHECK(volume.size(3) == feature.size(2) && volume.size(4) == feature.size(3), "FeatureAttention: volume ",
              volume.sizes(), " and feature ", feature.sizes(), " differ in resolution");
  auto gate = project->forward(torch::leaky_relu(bn->forward(reduce->forward(feature)), 0.01));  // B x Cv x H x W
  return volume * torch::sigmoid(gate).unsqueeze(2);
}

}  // namespace mlg_stereo
