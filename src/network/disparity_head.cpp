#include "mlg_stereo/network/disparity_head.hpp"

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace mlg_stereo {

torch::Tensor one_channel_conv3x3(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const auto c = x.size(1), h = x.size(2), w = x.size(3);
  // Tap t's contribution to every pixel, as a 1x1 convolution: B x 9 x H x W, then shifted into place.
  auto taps = torch::conv2d(x, weight.reshape({c, 9}).t().reshape({9, c, 1, 1}));
  auto padded = F::pad(taps, F::PadFuncOptions({1, 1, 1, 1}));
  auto out = bias.view({1, 1, 1, 1}).expand({x.size(0), 1, h, w}).clone();
  for (int64_t t = 0; t < 9; ++t) out = out + padded.narrow(1, t, 1).narrow(2, t / 3, h).narrow(3, t % 3, w);
  return out;
}

DisparityHeadImpl::DisparityHeadImpl(int64_t input_dim, int64_t hidden_channels) {
  conv1_ = register_module("conv1", nn::Conv2d(nn::Conv2dOptions(input_dim, hidden_channels, 3).padding(1)));
  conv2_ = register_module("conv2", nn::Conv2d(nn::Conv2dOptions(hidden_channels, 1, 3).padding(1)));
}

torch::Tensor DisparityHeadImpl::forward(const torch::Tensor& hidden) {
  return one_channel_conv3x3(torch::relu(conv1_(hidden)), conv2_->weight, conv2_->bias);
}

}  // namespace mlg_stereo
