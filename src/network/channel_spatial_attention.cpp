#include "mlg_stereo/network/channel_spatial_attention.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

ChannelAttentionEnhancementImpl::ChannelAttentionEnhancementImpl(int64_t channels) {
  TORCH_CHECK(channels % kReduction == 0, "ChannelAttentionEnhancement: ", channels,
              " channels are not a multiple of ", kReduction);
  const int64_t reduced = channels / kReduction;
  reduce_ = register_module("reduce", nn::Conv2d(nn::Conv2dOptions(channels, reduced, 1).bias(false)));
  expand_ = register_module("expand", nn::Conv2d(nn::Conv2dOptions(reduced, channels, 1).bias(false)));
}

torch::Tensor ChannelAttentionEnhancementImpl::forward(const torch::Tensor& x) {
  auto mlp = [this](const torch::Tensor& pooled) { return expand_(torch::relu(reduce_(pooled))); };
  auto average = x.mean({2, 3}, /*keepdim=*/true);  // B x C x 1 x 1
  auto maximum = x.amax({2, 3}, /*keepdim=*/true);
  return torch::sigmoid(mlp(average) + mlp(maximum));
}

SpatialAttentionExtractorImpl::SpatialAttentionExtractorImpl() {
  conv_ = register_module(
      "conv", nn::Conv2d(nn::Conv2dOptions(2, 1, kKernel).padding(kKernel / 2).bias(false)));
}

torch::Tensor SpatialAttentionExtractorImpl::forward(const torch::Tensor& x) {
  auto average = x.mean(1, /*keepdim=*/true);  // B x 1 x H x W
  auto maximum = x.amax(1, /*keepdim=*/true);
  return torch::sigmoid(conv_(torch::cat({average, maximum}, 1)));
}

}  // namespace mlg_stereo
