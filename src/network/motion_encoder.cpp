#include "mlg_stereo/network/motion_encoder.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

namespace {

nn::Conv2d same_conv(int64_t in, int64_t out, int64_t kernel) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).padding(kernel / 2));
}

}  // namespace

MotionEncoderImpl::MotionEncoderImpl(const ModelConfig& config) {
  const int64_t correlation_in = config.query_dim + config.lookup_channels();
  const int64_t w = config.motion_branch_dim;
  // Names follow IGEV's BasicMotionEncoder.
  convc1_ = register_module("convc1", same_conv(correlation_in, w, 1));
  convc2_ = register_module("convc2", same_conv(w, w, 3));
  convd1_ = register_module("convd1", same_conv(1, w, 7));
  convd2_ = register_module("convd2", same_conv(w, w, 3));
  conv_ = register_module("conv", same_conv(2 * w, config.motion_dim - 1, 3));
}

torch::Tensor MotionEncoderImpl::forward(const torch::Tensor& guidance, const torch::Tensor& lookup,
                                         const torch::Tensor& disparity) {
  auto cost = torch::relu(convc1_(torch::cat({guidance, lookup}, 1)));  // B x branch x H x W
  cost = torch::relu(convc2_(cost));
  auto disp = torch::relu(convd2_(torch::relu(convd1_(disparity))));    // B x branch x H x W
  auto merged = torch::relu(conv_(torch::cat({cost, disp}, 1)));         // B x (motion_dim - 1) x H x W
  // The raw disparity is passed on so that the GRU sees its absolute value.
  return torch::cat({merged, disparity}, 1);
}

}  // namespace mlg_stereo
