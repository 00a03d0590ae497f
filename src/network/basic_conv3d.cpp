#include "mlg_stereo/network/basic_conv3d.hpp"

#include "mlg_stereo/network/ops/cpu_features.hpp"
#include "mlg_stereo/network/ops/doubling_transposed_conv.hpp"

namespace mlg_stereo {

torch::Tensor fast_conv3d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                          int64_t stride, int64_t padding) {
  if (!cpu_float_inference({x, weight}) || !at::hasMKLDNN() || x.dim() != 5) {
    return torch::conv3d(x, weight, bias, stride, padding);
  }
  return at::mkldnn_convolution(x.contiguous(), weight.contiguous(), bias, {padding, padding, padding},
                                {stride, stride, stride}, {1, 1, 1}, 1);
}

BasicConv3dImpl::BasicConv3dImpl(const BasicConv3dOptions& o) {
  doubling_ = o.transposed && o.kernel == 4 && o.stride == 2 && o.padding == 1;
  stride_ = o.stride;
  padding_ = o.padding;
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
  torch::Tensor y;
  if (conv) {
    y = fast_conv3d(x, conv->weight, {}, stride_, padding_);
  } else if (x.is_cpu() && doubling_) {
    y = doubling_transposed_conv(x, deconv->weight);
  } else {
    y = deconv->forward(x);
  }
  if (!bn) return y;
  return torch::leaky_relu(bn->forward(y), 0.01);
}

}  // namespace mlg_stereo
