#include "mlg_stereo/network/doubling_deconv2d.hpp"

#include <vector>

namespace F = torch::nn::functional;

namespace mlg_stereo {

torch::Tensor doubling_transposed_conv2d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  TORCH_CHECK(x.dim() == 4 && weight.dim() == 4 && weight.size(2) == 4 && weight.size(3) == 4,
              "doubling_transposed_conv2d: expects N x C x H x W and a 4x4 kernel");
  const auto n = x.size(0), h = x.size(2), w = x.size(3), out = weight.size(1);
  // Output 2m + p takes inputs m - 1 + p and m + p through kernel taps 3 - p and 1 - p.
  const auto taps = [&](int64_t p) { return torch::tensor({3 - p, 1 - p}, x.options().dtype(torch::kLong)); };
  const auto padded = F::pad(x, F::PadFuncOptions({1, 1, 1, 1}));
  const auto kernel = weight.transpose(0, 1);  // Cout x Cin x 4 x 4
  std::vector<torch::Tensor> parities;
  for (int64_t a = 0; a < 2; ++a) {
    for (int64_t b = 0; b < 2; ++b) {
      auto k = kernel.index_select(2, taps(a)).index_select(3, taps(b));
      parities.push_back(torch::conv2d(padded.narrow(2, a, h + 1).narrow(3, b, w + 1), k, bias));  // N x Cout x H x W
    }
  }
  auto y = torch::stack(parities, 2).view({n, out, 2, 2, h, w});
  return y.permute({0, 1, 4, 2, 5, 3}).reshape({n, out, 2 * h, 2 * w});
}

torch::Tensor apply_transposed_conv2d(torch::nn::ConvTranspose2d layer, const torch::Tensor& x) {
  const auto& o = layer->options;
  const auto* padding = c10::get_if<torch::ExpandingArray<2>>(&o.padding());
  const bool doubling = (*o.kernel_size())[0] == 4 && (*o.kernel_size())[1] == 4 && (*o.stride())[0] == 2 &&
                        (*o.stride())[1] == 2 && padding != nullptr && (**padding)[0] == 1 && (**padding)[1] == 1 &&
                        (*o.output_padding())[0] == 0 && (*o.output_padding())[1] == 0 && o.groups() == 1 &&
                        (*o.dilation())[0] == 1 && (*o.dilation())[1] == 1;
  if (doubling && x.is_cpu()) return doubling_transposed_conv2d(x, layer->weight, layer->bias);
  return layer->forward(x);
}

}  // namespace mlg_stereo
