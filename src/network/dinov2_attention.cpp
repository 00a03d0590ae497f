#include "mlg_stereo/network/dinov2_attention.hpp"

#include "mlg_stereo/network/ops/attention_ops.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

Dinov2AttentionImpl::Dinov2AttentionImpl(int64_t dim, int64_t heads_) : heads(heads_) {
  qkv = register_module("qkv", nn::Linear(dim, 3 * dim));
  proj = register_module("proj", nn::Linear(dim, dim));
}

torch::Tensor Dinov2AttentionImpl::forward(const torch::Tensor& x) {
  const auto n = x.size(0), t = x.size(1), d = x.size(2);
  // N x T x 3D -> 3 x N x heads x T x head_dim
  auto parts = apply_linear(qkv, x).reshape({n, t, 3, heads, d / heads}).permute({2, 0, 3, 1, 4});
  auto out = scaled_dot_product(parts[0], parts[1], parts[2]);  // N x heads x T x head_dim
  return apply_linear(proj, out.transpose(1, 2).reshape({n, t, d}));
}

}  // namespace mlg_stereo
