#include "mlg_stereo/network/ops/doubling_transposed_conv.hpp"

#include <variant>
#include <vector>

#include "mlg_stereo/network/basic_conv3d.hpp"

namespace F = torch::nn::functional;

namespace mlg_stereo {

namespace {

// Output 2m + p takes inputs m - 1 + p and m + p through kernel taps 3 - p and 1 - p.
torch::Tensor taps(int64_t p, const torch::Tensor& like) {
  return torch::tensor({3 - p, 1 - p}, like.options().dtype(torch::kLong));
}

// 2-D with few output channels (the spx's 64 -> 9): one 3x3 convolution to the four parities' channels, each
// parity's 2x2 kernel placed at its offset in the 3x3 (2.25x the arithmetic), then a pixel shuffle. oneDNN
// runs nine output channels poorly: at 240 x 320, 64 -> 9, four parity convolutions take 29 ms, this 19 ms
// (at 32 -> 32 it is the other way round, 5.5 against 7.5-9 ms).
torch::Tensor shuffled_transposed_conv2d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const auto cin = weight.size(0), cout = weight.size(1);
  const auto kernel = weight.transpose(0, 1);  // Cout x Cin x 4 x 4
  std::vector<torch::Tensor> rows;
  for (int64_t a = 0; a < 2; ++a) {
    std::vector<torch::Tensor> cols;
    for (int64_t b = 0; b < 2; ++b) {
      const auto k = kernel.index_select(2, taps(a, x)).index_select(3, taps(b, x));  // Cout x Cin x 2 x 2
      cols.push_back(F::pad(k, F::PadFuncOptions({b, 1 - b, a, 1 - a})));             // at (a, b) in the 3x3
    }
    rows.push_back(torch::stack(cols, 1));  // Cout x 2 (b) x Cin x 3 x 3
  }
  const auto k3 = torch::stack(rows, 1).reshape({cout * 4, cin, 3, 3});  // channel = cout * 4 + a * 2 + b
  const auto b4 = bias.defined() ? bias.repeat_interleave(4) : torch::Tensor();
  return F::pixel_shuffle(torch::conv2d(x, k3, b4, 1, 1), 2);  // N x 4 Cout x H x W -> N x Cout x 2H x 2W
}

}  // namespace

torch::Tensor doubling_transposed_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const int64_t dims = x.dim() - 2;
  bool kernel4 = weight.dim() == x.dim();
  for (int64_t i = 2; kernel4 && i < weight.dim(); ++i) kernel4 = weight.size(i) == 4;
  TORCH_CHECK((dims == 2 || dims == 3) && kernel4,
              "doubling_transposed_conv: expects N x C x H x W or N x C x D x H x W and a kernel of 4 per dimension");
  if (dims == 2 && weight.size(1) < kShuffledBelowOutputChannels) return shuffled_transposed_conv2d(x, weight, bias);
  const auto padded = F::pad(x, F::PadFuncOptions(std::vector<int64_t>(2 * dims, 1)));
  const auto kernel = weight.transpose(0, 1);  // Cout x Cin x 4 x ...
  std::vector<torch::Tensor> parities;
  for (int64_t p = 0; p < (int64_t{1} << dims); ++p) {  // the first spatial dimension's parity is the high bit
    auto k = kernel;
    auto window = padded;
    for (int64_t i = 0; i < dims; ++i) {
      const int64_t a = (p >> (dims - 1 - i)) & 1;
      k = k.index_select(2 + i, taps(a, x));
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

torch::Tensor patch_transposed_conv2d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  TORCH_CHECK(x.dim() == 4 && weight.dim() == 4 && weight.size(0) == x.size(1) && weight.size(2) == weight.size(3),
              "patch_transposed_conv2d: expects N x C x H x W and a square C x Cout x s x s kernel; got ", x.sizes(),
              " and ", weight.sizes());
  const auto cin = weight.size(0), cout = weight.size(1), s = weight.size(2);
  const auto kernel = weight.permute({1, 2, 3, 0}).reshape({cout * s * s, cin, 1, 1});  // channel (cout, a, b)
  const auto bias_each = bias.defined() ? bias.repeat_interleave(s * s) : torch::Tensor();
  return F::pixel_shuffle(torch::conv2d(x, kernel, bias_each), s);  // N x Cout s² x H x W -> N x Cout x sH x sW
}

torch::Tensor apply_transposed_conv2d(torch::nn::ConvTranspose2d layer, const torch::Tensor& x) {
  const auto& o = layer->options;
  // padding_t is c10::variant in libtorch 1.x and std::variant in 2.x: with std::get_if visible, argument
  // dependent lookup picks c10::get_if for the former, so one spelling compiles against both.
  using std::get_if;
  const auto* padding = get_if<torch::ExpandingArray<2>>(&o.padding());
  const auto k = *o.kernel_size(), s = *o.stride();
  const bool plain = (*o.output_padding())[0] == 0 && (*o.output_padding())[1] == 0 && o.groups() == 1 &&
                     (*o.dilation())[0] == 1 && (*o.dilation())[1] == 1 && padding != nullptr && x.is_cpu();
  if (!plain) return layer->forward(x);  // padding is only read once known to be numbers
  const auto p = **padding;
  if (k[0] == 4 && k[1] == 4 && s[0] == 2 && s[1] == 2 && p[0] == 1 && p[1] == 1) {
    return doubling_transposed_conv(x, layer->weight, layer->bias);
  }
  if (k[0] == s[0] && k[1] == s[1] && k[0] == k[1] && p[0] == 0 && p[1] == 0) {
    return patch_transposed_conv2d(x, layer->weight, layer->bias);
  }
  return layer->forward(x);
}

}  // namespace mlg_stereo
