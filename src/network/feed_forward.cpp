#include "mlg_stereo/network/feed_forward.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace mlg_stereo {

FeedForwardImpl::FeedForwardImpl(int64_t dim, int64_t hidden) {
  fc1 = register_module("fc1", torch::nn::Linear(dim, hidden));
  fc2 = register_module("fc2", torch::nn::Linear(hidden, dim));
}

torch::Tensor FeedForwardImpl::forward(const torch::Tensor& x) { return apply_linear(fc2, torch::gelu(apply_linear(fc1, x))); }

}  // namespace mlg_stereo
