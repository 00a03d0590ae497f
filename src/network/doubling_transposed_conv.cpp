#include "mlg_stereo/network/doubling_transposed_conv.hpp"

#include <vector>

#include "mlg_stereo/network/basic_conv3d.hpp"

namespace F = torch::nn::functional;

namespace mlg_stereo {

torch::Tensor doubling_transposed_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const int64_t dims = x.dim() - 2;
  bool kernel4 = weight.dim() == x.dim();
  for (int64_t i = 2; kernel4 && i < weight.dim(); ++i) kernel4 = weight.size(i) == 4;
  TORCH_CHECK((dims == 2 || dims == 3) && kernel4,
              "doubling_transposed_conv: expects N x C x H x W or N x C x D x H x W and a kernel of 4 per dimension");
  // Output 2m + p takes inputs m - 1 + p and m + p through kernel taps 3 - p and 1 - p.
  const auto taps = [&](int64_t p) { return torch::tensor({3 - p, 1 - p}, x.options().dtype(torch::kLong)); };
  const auto padded = F::pad(x, F::PadFuncOptions(std::vector<int64_t>(2 * dims, 1)));
  const auto kernel = weight.transpose(0, 1);  // Cout x Cin x 4 x ...
  std::vector<torch::Tensor> parities;
  for (int64_t p = 0; p < (int64_t{1} << dims); ++p) {  // the first spatial dimension's parity is the high bit
    auto k = kernel;
    auto window = padded;
    for (int64_t i = 0; i < dims; ++i) {
      const int64_t a = (p >> (dims - 1 - i)) & 1;
      k = k.index_select(2 + i, taps(a));
      window = window.narrow(2 + i, a, x.size(2 + i) + 1);
    }
    parities.push_back(dims == 3 ? fast_conv3d(window, k, bias) : torch::conv2d(window, k, bias));  // N x Cout x ...
  }
  // N x Cout x (2 per dimension) x (sizes) -> each size interleaved with its parity.
  std::vector<int64_t> shape{x.size(0), weight.size(1)}, order{0, 1}, doubled{x.size(0), weight.size(1)};
  for (int64_t i = 0; i < dims; ++i) shape.push_back(2);
  for (int64_t i = 0; i < dims; ++i) {
    shape.push_back(x.size(2 + i));
    order.insert(order.end(), {2 + dims + i, 2 + i});
    doubled.push_back(2 * x.size(2 + i));
  }
  return torch::stack(parities, 2).view(shape).permute(order).reshape(doubled);
}

torch::Tensor apply_transposed_conv2d(torch::nn::ConvTranspose2d layer, const torch::Tensor& x) {
  const auto& o = layer->options;
  const auto* padding = c10::get_if<torch::ExpandingArray<2>>(&o.padding());
  const bool doubling = (*o.kernel_size())[0] == 4 && (*o.kernel_size())[1] == 4 && (*o.stride())[0] == 2 &&
                        (*o.stride())[1] == 2 && padding != nullptr && (**padding)[0] == 1 && (**padding)[1] == 1 &&
                        (*o.output_padding())[0] == 0 && (*o.output_padding())[1] == 0 && o.groups() == 1 &&
                        (*o.dilation())[0] == 1 && (*o.dilation())[1] == 1;
  if (doubling && x.is_cpu()) return doubling_transposed_conv(x, layer->weight, layer->bias);
  return layer->forward(x);
}

}  // namespace mlg_stereo
