#include "mlg_stereo/network/attention_ops.hpp"

#include <cmath>

namespace mlg_stereo {

torch::Tensor scaled_dot_product(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
#if TORCH_VERSION_MAJOR >= 2
  return at::scaled_dot_product_attention(q, k, v);
#else
  const double scale = 1.0 / std::sqrt(static_cast<double>(q.size(-1)));
  auto logits = torch::matmul(q * scale, k.transpose(-2, -1));  // N x h x Lq x Lk
  return torch::matmul(torch::softmax(logits, -1), v);
#endif
}

torch::Tensor multi_head_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                   int64_t heads) {
  const auto n = q.size(0);
  auto split = [&](const torch::Tensor& t) {  // N x L x (h*d) -> N x h x L x d
    return t.reshape({n, t.size(1), heads, t.size(2) / heads}).transpose(1, 2);
  };
  auto out = scaled_dot_product(split(q), split(k), split(v));  // N x h x Lq x dv
  return out.transpose(1, 2).reshape({n, q.size(1), v.size(2)});
}

}  // namespace mlg_stereo
