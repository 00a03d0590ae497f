#include "mlg_stereo/network/locally_grouped_attention.hpp"

#include "mlg_stereo/network/ops/attention_ops.hpp"
#include "mlg_stereo/network/positional_encoding.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace mlg_stereo {
namespace {

// B x L x H x W x D -> (B*L*H/ws*W/ws) x ws*ws x D, windows row-major, tokens row-major inside.
torch::Tensor to_windows(const torch::Tensor& x, int64_t ws) {
  const auto b = x.size(0), l = x.size(1), h = x.size(2), w = x.size(3), d = x.size(4);
  return x.reshape({b, l, h / ws, ws, w / ws, ws, d}).permute({0, 1, 2, 4, 3, 5, 6}).reshape({-1, ws * ws, d});
}

// Inverse of to_windows for a B x L x H x W target.
torch::Tensor from_windows(const torch::Tensor& windows, int64_t b, int64_t l, int64_t h, int64_t w, int64_t ws) {
  const auto d = windows.size(2);
  return windows.reshape({b, l, h / ws, w / ws, ws, ws, d}).permute({0, 1, 2, 4, 3, 5, 6}).reshape({b, l, h, w, d});
}

// ws*ws x n encoding of the (column, row) position inside a window.
torch::Tensor window_encoding(int64_t ws, int64_t n, const torch::TensorOptions& options) {
  auto index = torch::arange(ws * ws, options.dtype(torch::kLong));
  return sine_encoding_2d(index.remainder(ws).to(options.dtype()), index.div(ws, "floor").to(options.dtype()), n);
}

}  // namespace

LocallyGroupedAttentionImpl::LocallyGroupedAttentionImpl(const ModelConfig& config)
    : heads(config.attention_heads), window(config.lsa_window) {
  const auto c = config.latent_dim, qk_in = c + config.context_dim;
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  context_proj = register_module("context_proj", torch::nn::Linear(config.feature_dim, config.context_dim));
  q = register_module("q", torch::nn::Linear(qk_in, c));
  k = register_module("k", torch::nn::Linear(qk_in, c));
  v = register_module("v", torch::nn::Linear(c, c));
  proj = register_module("proj", torch::nn::Linear(c, c));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  mlp = register_module("mlp", FeedForward(c, config.mlp_ratio * c));
}

torch::Tensor LocallyGroupedAttentionImpl::attend(const torch::Tensor& x, const torch::Tensor& feature) {
  const auto b = x.size(0), l = x.size(1), h = x.size(2), w = x.size(3);
  TORCH_CHECK(h % window == 0 && w % window == 0, "LocallyGroupedAttention: ", h, " x ", w,
              " is not a multiple of the window ", window);
  auto context = apply_linear(context_proj, feature).unsqueeze(1).expand({b, l, h, w, -1});  // B x L x H x W x Cctx
  auto qk_in = to_windows(torch::cat({x, context}, -1), window);                        // nW x ws² x (C+Cctx)
  qk_in = qk_in + window_encoding(window, qk_in.size(2), qk_in.options());
  auto out = multi_head_attention(apply_linear(q, qk_in), apply_linear(k, qk_in), apply_linear(v, to_windows(x, window)), heads);
  return apply_linear(proj, from_windows(out, b, l, h, w, window));
}

torch::Tensor LocallyGroupedAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& feature) {
  auto y = x + attend(norm1->forward(x), feature);
  return y + mlp->forward(norm2->forward(y));
}

}  // namespace mlg_stereo
