#include "mlg_stereo/network/basic_conv3d.hpp"

#include "mlg_stereo/network/ops/cpu_features.hpp"
#include "mlg_stereo/network/ops/doubling_transposed_conv.hpp"
#include "mlg_stereo/network/ops/operator_check.hpp"

namespace mlg_stereo {

torch::Tensor fast_conv3d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                          int64_t stride, int64_t padding) {
  if (!cpu_float_inference({x, weight}) || x.dim() != 5) return torch::conv3d(x, weight, bias, stride, padding);
  if (!operator_routes().direct_onednn_conv3d) {
    WithoutOneDnn native;
    return torch::conv3d(x, weight, bias, stride, padding);
  }
  return network_operators().conv3d(x, weight, bias, stride, padding);
}

torch::Tensor transposed_conv3d(const torch::Tensor& x, const torch::Tensor& weight, int64_t stride, int64_t padding) {
  if (!x.is_cpu()) return torch::conv_transpose3d(x, weight, {}, stride, padding);
  if (weight.size(2) == 4 && stride == 2 && padding == 1) return doubling_transposed_conv(x, weight);
  if (!operator_routes().libtorch_transposed_conv3d) return transposed_conv3d_by_convolution(x, weight, stride, padding);
  return network_operators().transposed_conv3d(x, weight, {}, stride, padding);
}

BasicConv3dImpl::BasicConv3dImpl(const BasicConv3dOptions& o) {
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

const BasicConv3dImpl::Folded& BasicConv3dImpl::folded() {
  // Each tensor's storage and version: an in-place update (an optimiser step, a loaded state dict) or new
  // storage (set_data, a move) makes the folded pair again.
  std::vector<int64_t> versions;
  for (const auto* t : {&conv->weight, &bn->weight, &bn->bias, &bn->running_mean, &bn->running_var}) {
    versions.push_back(static_cast<int64_t>(t->_version()));
    versions.push_back(reinterpret_cast<int64_t>(t->data_ptr()));
  }
  if (folded_.weight.defined() && versions == folded_.versions) return folded_;
  torch::NoGradGuard no_grad;
  const auto scale = bn->weight / torch::sqrt(bn->running_var + bn->options.eps());  // per output channel
  folded_.weight = (conv->weight * scale.view({-1, 1, 1, 1, 1})).contiguous();
  folded_.bias = bn->bias - bn->running_mean * scale;
  folded_.versions = versions;
  return folded_;
}

torch::Tensor BasicConv3dImpl::forward(const torch::Tensor& x) {
  if (conv && bn && !is_training() && cpu_float_inference({x, conv->weight, bn->weight})) {
    const Folded& f = folded();
    auto y = fast_conv3d(x, f.weight, f.bias, stride_, padding_);
    return torch::leaky_relu_(y, 0.01);  // in place: y is this call's own
  }
  torch::Tensor y;
  if (conv) {
    y = fast_conv3d(x, conv->weight, {}, stride_, padding_);
  } else {
    y = transposed_conv3d(x, deconv->weight, stride_, padding_);
  }
  if (!bn) return y;
  return torch::leaky_relu(bn->forward(y), 0.01);
}

}  // namespace mlg_stereo
