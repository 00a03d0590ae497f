#include "mlg_stereo/network/disparity_attention.hpp"

#include "mlg_stereo/network/ops/attention_ops.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace mlg_stereo {

DisparityAttentionImpl::DisparityAttentionImpl(const ModelConfig& config) : heads(config.attention_heads) {
  const auto c = config.latent_dim;
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  q = register_module("q", torch::nn::Linear(c, c));
  k = register_module("k", torch::nn::Linear(c, c));
  v = register_module("v", torch::nn::Linear(c, c));
  proj = register_module("proj", torch::nn::Linear(c, c));
  ffn = register_module("ffn", FeedForward(c, c));
}

torch::Tensor DisparityAttentionImpl::forward(const torch::Tensor& x) {
  auto u = norm1->forward(x);
  auto y = x + apply_linear(proj, multi_head_attention(apply_linear(q, u), apply_linear(k, u), apply_linear(v, u), heads));
  return y + ffn->forward(norm2->forward(y));
}

}  // namespace mlg_stereo
