#include "mlg_stereo/network/ops/attention_ops.hpp"

#include "mlg_stereo/network/ops/cpu_attention_kernel.hpp"
#include "mlg_stereo/network/ops/operator_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

namespace mlg_stereo {
namespace {

torch::Tensor unfused_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  const double scale = 1.0 / std::sqrt(static_cast<double>(q.size(-1)));
  auto logits = torch::matmul(q * scale, k.transpose(-2, -1));  // ... x Lq x Lk
  return torch::matmul(torch::softmax(logits, -1), v);
}

#if TORCH_VERSION_MAJOR < 2
// One query per item (the LGRU's guidance: a query per pixel against a few GCV tokens): the logits and the
// weighted sum as reductions, instead of 1.13's one tiny matrix product per item and head.
torch::Tensor single_query_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  const double scale = 1.0 / std::sqrt(static_cast<double>(q.size(-1)));
  auto weights = torch::softmax((q * k).sum(-1, true) * scale, -2);  // ... x Lk x 1
  return (weights * v).sum(-2, true);                                // ... x 1 x dv
}
#endif

}  // namespace

torch::Tensor attention_in_blocks(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                  int64_t max_logits) {
  const int64_t lq = q.size(-2);
  const int64_t logits = q.numel() / std::max<int64_t>(1, q.size(-1)) * k.size(-2);
  if (logits <= max_logits || q.numel() == 0) return unfused_attention(q, k, v);
  std::vector<torch::Tensor> parts;
  const int64_t n = q.size(0);
  if (q.dim() > 2 && n > 1) {  // whole leading items first: k and v are split with q
    const int64_t step = std::max<int64_t>(1, max_logits / (logits / n));
    for (int64_t s = 0; s < n; s += step) {
      const int64_t len = std::min(step, n - s);
      parts.push_back(attention_in_blocks(q.narrow(0, s, len), k.narrow(0, s, len), v.narrow(0, s, len), max_logits));
    }
    return torch::cat(parts, 0);
  }
  const int64_t rows = std::max<int64_t>(1, max_logits / (logits / lq));  // one item: split its queries
  for (int64_t s = 0; s < lq; s += rows) {
    parts.push_back(unfused_attention(q.narrow(-2, s, std::min(rows, lq - s)), k, v));
  }
  return torch::cat(parts, -2);
}

// libtorch 2.x has a fused CPU attention of its own, but ours measured faster there too (libtorch 2.6,
// 640x480, 8 iterations: tiny_fast 2.60-2.90 s against 2.97-3.49 s, tiny 4.13-4.37 s against 5.53-5.89 s;
// docs/performance.md). MLG_STEREO_ATTENTION=libtorch selects libtorch's, to time the two again.
static bool our_cpu_kernels_first() {
#if TORCH_VERSION_MAJOR >= 2
  static const bool kernels = [] {
    const char* choice = std::getenv("MLG_STEREO_ATTENTION");
    return !(choice != nullptr && std::string(choice) == "libtorch");
  }();
  return kernels;
#else
  return true;
#endif
}

torch::Tensor scaled_dot_product(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  if (!operator_routes().attention_kernels) return attention_in_blocks(q, k, v);
  return network_operators().attention(q, k, v);
}

torch::Tensor attention_kernels(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  if (our_cpu_kernels_first()) {  // both check for float32 CPU inference on x86-64 themselves
    if (fused_cpu_attention_applies(q, k, v)) return fused_cpu_attention(q, k, v);
    if (single_query_cpu_attention_applies(q, k, v)) return single_query_cpu_attention(q, k, v);
  }
#if TORCH_VERSION_MAJOR >= 2
  return at::scaled_dot_product_attention(q, k, v);
#else
  if (q.size(-2) == 1 && k.size(-2) <= 64) return single_query_attention(q, k, v);
  return attention_in_blocks(q, k, v);
#endif
}

torch::Tensor shared_query_attention_in_blocks(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                               int64_t heads, int64_t max_elements) {
  const auto l = q.size(0), n = k.size(0), t = k.size(1), d = q.size(1) / heads, dv = v.size(2) / heads;
  // (h*d) x (h*L), entry ((h1, i), (h2, j)) = q[j, h1, i] / sqrt(d) if h1 == h2 else 0.
  auto scaled = (q * (1.0 / std::sqrt(static_cast<double>(d)))).view({l, heads, d}).permute({1, 2, 0});  // h x d x L
  // eye has no bf16 CPU kernel in libtorch 1.13: made in fp32, then cast.
  auto diagonal = torch::eye(heads, q.options().dtype(torch::kFloat32)).to(q.scalar_type()).view({heads, 1, heads, 1});
  auto block = (scaled.unsqueeze(2) * diagonal).reshape({heads * d, heads * l});
  auto logits = torch::mm(k.reshape({n * t, heads * d}), block).view({n, t, heads, l});
  auto weights = torch::softmax(logits, 1).unsqueeze(-1);  // over the T keys: N x T x h x L x 1
  auto values = v.reshape({n, t, heads, 1, dv});
  const auto step = std::max<int64_t>(1, max_elements / (t * heads * l * dv));
  std::vector<torch::Tensor> parts;
  for (int64_t s = 0; s < n; s += step) {
    const auto len = std::min(step, n - s);
    parts.push_back((weights.narrow(0, s, len) * values.narrow(0, s, len)).sum(1));  // len x h x L x dv
  }
  return torch::cat(parts, 0).permute({0, 2, 1, 3}).reshape({n, l, heads * dv});
}

torch::Tensor shared_query_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                     int64_t heads) {
  const auto n = k.size(0), l = q.size(0), t = k.size(1);
  if (our_cpu_kernels_first() && operator_routes().attention_kernels) {
    auto qs = q.view({1, l, heads, -1}).expand({n, l, heads, q.size(1) / heads}).transpose(1, 2);  // N x h x L x d
    auto ks = k.view({n, t, heads, -1}).transpose(1, 2), vs = v.view({n, t, heads, -1}).transpose(1, 2);
    if (fused_cpu_attention_applies(qs, ks, vs)) {  // q is read once per item through its zero stride
      return fused_cpu_attention(qs, ks, vs).transpose(1, 2).reshape({n, l, v.size(2)});
    }
  }
#if TORCH_VERSION_MAJOR >= 2
  return multi_head_attention(q.unsqueeze(0).expand({n, -1, -1}), k, v, heads);  // libtorch's fused kernels
#else
  return shared_query_attention_in_blocks(q, k, v, heads);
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
