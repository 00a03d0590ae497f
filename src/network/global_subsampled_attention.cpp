#include "mlg_stereo/network/global_subsampled_attention.hpp"

#include <algorithm>

#include "mlg_stereo/network/ops/attention_ops.hpp"
#include "mlg_stereo/network/positional_encoding.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace mlg_stereo {

GlobalSubsampledAttentionImpl::GlobalSubsampledAttentionImpl(const ModelConfig& config)
    : heads(config.attention_heads), ratio(config.gsa_ratio) {
  const auto c = config.latent_dim, qk_in = c + config.context_dim;
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  context_proj = register_module("context_proj", torch::nn::Linear(config.feature_dim, config.context_dim));
  q = register_module("q", torch::nn::Linear(qk_in, c));
  sr_key = register_module("sr_key", torch::nn::Conv2d(torch::nn::Conv2dOptions(qk_in, c, ratio).stride(ratio)));
  sr_value = register_module("sr_value", torch::nn::Conv2d(torch::nn::Conv2dOptions(c, c, ratio).stride(ratio)));
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  k = register_module("k", torch::nn::Linear(c, c));
  v = register_module("v", torch::nn::Linear(c, c));
  proj = register_module("proj", torch::nn::Linear(c, c));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  mlp = register_module("mlp", FeedForward(c, config.mlp_ratio * c));
}

torch::Tensor GlobalSubsampledAttentionImpl::grid_encoding(int64_t rows, int64_t cols, int64_t step, int64_t n,
                                                           const torch::TensorOptions& options) {
  return grids_.get({rows, cols, step, n}, options, [&] {  // row-major
    auto index = torch::arange(rows * cols, options.dtype(torch::kLong));
    auto column = (index.remainder(cols) * step).to(options.dtype());
    auto row = (index.div(cols, "floor") * step).to(options.dtype());
    return sine_encoding_2d(column, row, n);
  });
}

// x: N x H x W x D -> N x (H/sr * W/sr) x C after the strided conv and the shared LayerNorm.
torch::Tensor GlobalSubsampledAttentionImpl::subsample(torch::nn::Conv2d conv, const torch::Tensor& x) {
  auto y = conv->forward(x.permute({0, 3, 1, 2}));  // N x C x H/sr x W/sr
  return norm->forward(y.flatten(2).transpose(1, 2));
}

// The logits of all N queries against the N/sr² keys would grow quadratically in N: split the queries.
torch::Tensor GlobalSubsampledAttentionImpl::attention_in_chunks(const torch::Tensor& q, const torch::Tensor& k,
                                                                 const torch::Tensor& v) {
  const auto n = q.size(1);
  const auto rows = std::max<int64_t>(1, max_logit_elements / (q.size(0) * heads * k.size(1)));
  if (rows >= n) return multi_head_attention(q, k, v, heads);
  std::vector<torch::Tensor> parts;
  for (int64_t start = 0; start < n; start += rows) {
    parts.push_back(multi_head_attention(q.narrow(1, start, std::min(rows, n - start)), k, v, heads));
  }
  return torch::cat(parts, 1);
}

torch::Tensor GlobalSubsampledAttentionImpl::attend(const torch::Tensor& x, const torch::Tensor& feature) {
  const auto b = x.size(0), l = x.size(1), h = x.size(2), w = x.size(3), c = x.size(4);
  TORCH_CHECK(h % ratio == 0 && w % ratio == 0, "GlobalSubsampledAttention: ", h, " x ", w,
              " is not a multiple of the sub-sampling ratio ", ratio);
  auto context = apply_linear(context_proj, feature).unsqueeze(1).expand({b, l, h, w, -1});
  auto qk_in = torch::cat({x, context}, -1).reshape({b * l, h, w, -1});  // BL x H x W x (C+Cctx)
  auto query = apply_linear(q, qk_in.reshape({b * l, h * w, -1}) + grid_encoding(h, w, 1, qk_in.size(3), x.options()));
  // Sub-sampled cell (i, j) is encoded at the coordinates of its top-left pixel (sr j, sr i).
  auto keys = subsample(sr_key, qk_in) + grid_encoding(h / ratio, w / ratio, ratio, c, x.options());
  auto values = subsample(sr_value, x.reshape({b * l, h, w, c}));
  auto out = attention_in_chunks(query, apply_linear(k, keys), apply_linear(v, values));  // BL x HW x C
  return apply_linear(proj, out.reshape({b, l, h, w, c}));
}

torch::Tensor GlobalSubsampledAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& feature) {
  auto y = x + attend(norm1->forward(x), feature);
  return y + mlp->forward(norm2->forward(y));
}

}  // namespace mlg_stereo
