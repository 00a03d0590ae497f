#include "mlg_stereo/network/dinov2_mlp.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

Dinov2MlpImpl::Dinov2MlpImpl(int64_t dim, int64_t hidden) {
  fc1 = register_module("fc1", nn::Linear(dim, hidden));
  fc2 = register_module("fc2", nn::Linear(hidden, dim));
}

torch::Tensor Dinov2MlpImpl::forward(const torch::Tensor& x) {
  return fc2->forward(torch::gelu(fc1->forward(x)));
}

}  // namespace mlg_stereo
