#include "mlg_stereo/network/disparity_head.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

DisparityHeadImpl::DisparityHeadImpl(int64_t input_dim) {
  conv1_ = register_module("conv1", nn::Conv2d(nn::Conv2dOptions(input_dim, kHiddenChannels, 3).padding(1)));
  conv2_ = register_module("conv2", nn::Conv2d(nn::Conv2dOptions(kHiddenChannels, 1, 3).padding(1)));
}

torch::Tensor DisparityHeadImpl::forward(const torch::Tensor& hidden) {
  return conv2_(torch::relu(conv1_(hidden)));
}

}  // namespace mlg_stereo
