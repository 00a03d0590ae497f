#include "mlg_stereo/network/dinov2_mlp.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

Dinov2MlpImpl::Dinov2MlpImpl(int64_t dim, int64_t hidden) {
  fc1 = register_module("fc1", nn::Linear(dim, hidden));
  fc2 = register_module("fc2", nn::Linear(hidden, dim));
}

torch::Tensor Dinov2MlpImpl::forward(const torch::Tensor& x) {
  return apply_linear(fc2, torch::gelu(apply_linear(fc1, x)));
}

}  // namespace mlg_stereo
