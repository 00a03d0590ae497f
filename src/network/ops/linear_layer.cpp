#include "mlg_stereo/network/ops/linear_layer.hpp"

#include "mlg_stereo/network/ops/cpu_features.hpp"
#include "mlg_stereo/network/ops/operator_check.hpp"

#include <vector>

namespace mlg_stereo {

torch::Tensor apply_linear(const torch::nn::Linear& layer, const torch::Tensor& x) {
  const auto& weight = layer->weight;
  const int64_t in = weight.size(1), out = weight.size(0);
  const int64_t rows = x.dim() == 0 ? 0 : x.numel() / in;
  if (!cpu_float_inference({x, weight}) || rows < kLinearConvolutionRows || x.size(-1) != in ||
      !operator_routes().pointwise_convolution) {
    return torch::nn::functional::linear(x, weight, layer->bias);
  }
  auto image = x.contiguous().view({1, rows, 1, in}).permute({0, 3, 1, 2});  // 1 x in x rows x 1, channels last
  auto y = network_operators().pointwise(image, weight.view({out, in, 1, 1}), layer->bias);  // 1 x out x rows x 1
  std::vector<int64_t> shape(x.sizes().begin(), x.sizes().end());
  shape.back() = out;
  return y.permute({0, 2, 3, 1}).reshape(shape);
}

}  // namespace mlg_stereo
