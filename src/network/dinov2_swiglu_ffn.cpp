#include "mlg_stereo/network/dinov2_swiglu_ffn.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

Dinov2SwigluFfnImpl::Dinov2SwigluFfnImpl(int64_t dim, int64_t hidden) {
  w12 = register_module("w12", nn::Linear(dim, 2 * hidden));
  w3 = register_module("w3", nn::Linear(hidden, dim));
}

torch::Tensor Dinov2SwigluFfnImpl::forward(const torch::Tensor& x) {
  auto halves = apply_linear(w12, x).chunk(2, -1);
  return apply_linear(w3, torch::silu(halves[0]) * halves[1]);
}

}  // namespace mlg_stereo
