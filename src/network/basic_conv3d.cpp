#include "mlg_stereo/network/basic_conv3d.hpp"

#include <vector>

namespace F = torch::nn::functional;

namespace mlg_stereo {

torch::Tensor fast_conv3d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                          int64_t stride, int64_t padding) {
  const bool gradients = torch::GradMode::is_enabled() && (x.requires_grad() || weight.requires_grad());
  if (!x.is_cpu() || x.scalar_type() != torch::kFloat || gradients || !at::hasMKLDNN() || x.dim() != 5) {
    return torch::conv3d(x, weight, bias, stride, padding);
  }
  return at::mkldnn_convolution(x.contiguous(), weight.contiguous(), bias, {padding, padding, padding},
                                {stride, stride, stride}, {1, 1, 1}, 1);
}

torch::Tensor doubling_transposed_conv3d(const torch::Tensor& x, const torch::Tensor& weight) {
  TORCH_CHECK(x.dim() == 5 && weight.dim() == 5 && weight.size(2) == 4 && weight.size(3) == 4 && weight.size(4) == 4,
              "doubling_transposed_conv3d: expects N x C x D x H x W and a 4x4x4 kernel");
  const auto n = x.size(0), d = x.size(2), h = x.size(3), w = x.size(4), out = weight.size(1);
  // Output 2m + p takes inputs m - 1 + p and m + p through kernel taps 3 - p and 1 - p.
  const auto taps = [&](int64_t p) { return torch::tensor({3 - p, 1 - p}, x.options().dtype(torch::kLong)); };
  const auto padded = F::pad(x, F::PadFuncOptions({1, 1, 1, 1, 1, 1}));
  const auto kernel = weight.transpose(0, 1);  // Cout x Cin x 4 x 4 x 4
  std::vector<torch::Tensor> parities;
  for (int64_t a = 0; a < 2; ++a) {
    for (int64_t b = 0; b < 2; ++b) {
      for (int64_t c = 0; c < 2; ++c) {
        auto k = kernel.index_select(2, taps(a)).index_select(3, taps(b)).index_select(4, taps(c));
        auto window = padded.narrow(2, a, d + 1).narrow(3, b, h + 1).narrow(4, c, w + 1);
        parities.push_back(fast_conv3d(window, k));  // N x Cout x D x H x W
      }
    }
  }
  auto y = torch::stack(parities, 2).view({n, out, 2, 2, 2, d, h, w});
  return y.permute({0, 1, 5, 2, 6, 3, 7, 4}).reshape({n, out, 2 * d, 2 * h, 2 * w});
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
    y = doubling_transposed_conv3d(x, deconv->weight);
  } else {
    y = deconv->forward(x);
  }
  if (!bn) return y;
  return torch::leaky_relu(bn->forward(y), 0.01);
}

}  // namespace mlg_stereo
