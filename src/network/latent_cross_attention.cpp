#include "mlg_stereo/network/latent_cross_attention.hpp"

#include "mlg_stereo/network/ops/attention_ops.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace mlg_stereo {

LatentCrossAttentionImpl::LatentCrossAttentionImpl(const ModelConfig& config) : heads(config.attention_heads) {
  const auto c = config.latent_dim, token_dim = 2 * config.embed_dim;
  latents = register_parameter("latents", torch::randn({config.latent_tokens, c}));
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({c})));
  q = register_module("q", torch::nn::Linear(c, c));
  k = register_module("k", torch::nn::Linear(token_dim, c));
  v = register_module("v", torch::nn::Linear(token_dim, c));
  proj = register_module("proj", torch::nn::Linear(c, c));
  ffn = register_module("ffn", FeedForward(c, c));
}

torch::Tensor LatentCrossAttentionImpl::forward(const torch::Tensor& tokens) {
  // The queries are the same for every pixel: projected once.
  auto query = apply_linear(q, norm1->forward(latents));  // L x C
  auto attended = shared_query_attention(query, apply_linear(k, tokens), apply_linear(v, tokens), heads);  // N x L x C
  auto s = latents.unsqueeze(0) + apply_linear(proj, attended);
  return s + ffn->forward(norm2->forward(s));
}

}  // namespace mlg_stereo
