#include "mlg_stereo/network/basic_conv3d.hpp"

namespace mlg_stereo {

BasicConv3dImpl::BasicConv3dImpl(const BasicConv3dOptions& o) {
  if (o.transposed) {
    deconv = register_module("conv", torch::nn::ConvTranspose3d(
                                         torch::nn::ConvTranspose3dOptions(o.in_channels, o.out_channels, o.kernel)
                                             .stride(o.stride).padding(o.padding).bias(false)));
  } else {
    conv = register_module("conv", torch::nn::Conv3d(torch::nn::Conv3dOptions(o.in_channels, o.out_channels, o.kernel)
                                                         .stride(o.stride).padding(o.padding).bias(false)));
  }
  if (o.norm_and_activation) bn = register_module("bn", torch::nn::BatchNorm3d(o.out_channels));
}

torch::Tensor BasicConv3dImpl::forward(const torch::Tensor& x) {
  auto y = conv ? conv->forward(x) : deconv->forward(x);
  if (!bn) return y;
  return torch::leaky_relu(bn->forward(y), 0.01);
}

}  // namespace mlg_stereo
