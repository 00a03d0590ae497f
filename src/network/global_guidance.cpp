#include "mlg_stereo/network/global_guidance.hpp"

#include "mlg_stereo/network/ops/attention_ops.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"
#include "mlg_stereo/network/positional_encoding.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

namespace {

// B x C x H x W -> (B*H*W) x 1 x C: one token per pixel, in the GCV's pixel order.
torch::Tensor pixels_to_tokens(const torch::Tensor& map) {
  return map.permute({0, 2, 3, 1}).reshape({-1, 1, map.size(1)});
}

// (B*H*W) x 1 x C -> B x C x H x W, the shape of `like`.
torch::Tensor tokens_to_pixels(const torch::Tensor& tokens, const torch::Tensor& like) {
  return tokens.reshape({like.size(0), like.size(2), like.size(3), tokens.size(2)}).permute({0, 3, 1, 2});
}

}  // namespace

GlobalGuidanceImpl::GlobalGuidanceImpl(const ModelConfig& config)
    : query_dim_(config.query_dim), heads_(config.attention_heads) {
  TORCH_CHECK(query_dim_ % heads_ == 0, "GlobalGuidance: query_dim ", query_dim_, " is not a multiple of ",
              heads_, " heads");
  const int64_t cq = query_dim_;
  query_encoder_ = register_module(
      "query_encoder", nn::Sequential(nn::Conv2d(nn::Conv2dOptions(config.lookup_channels(), cq, 1)),
                                      nn::GELU(), nn::Conv2d(nn::Conv2dOptions(cq, cq, 1))));
  norm1_ = register_module("norm1", nn::LayerNorm(nn::LayerNormOptions({cq})));
  norm2_ = register_module("norm2", nn::LayerNorm(nn::LayerNormOptions({cq})));
  q_ = register_module("q", nn::Linear(cq, cq));
  k_ = register_module("k", nn::Linear(config.latent_dim, cq));
  v_ = register_module("v", nn::Linear(config.latent_dim, cq));
  proj_ = register_module("proj", nn::Linear(2 * cq, cq));
  ffn_ = register_module("ffn", nn::Sequential(nn::Linear(cq, cq), nn::GELU(), nn::Linear(cq, cq)));
}

GuidanceMemory GlobalGuidanceImpl::keys_values(const torch::Tensor& gcv) {
  TORCH_CHECK(gcv.dim() == 3, "GlobalGuidance: GCV must be P x L x C, got ", gcv.sizes());
  return {apply_linear(k_, gcv), apply_linear(v_, gcv)};
}

torch::Tensor GlobalGuidanceImpl::encode_query(const torch::Tensor& lookup) { return query_encoder_->forward(lookup); }

torch::Tensor GlobalGuidanceImpl::forward(const torch::Tensor& lookup, const torch::Tensor& disparity,
                                          const GuidanceMemory& memory) {
  auto query_map = encode_query(lookup);     // B x Cq x H4 x W4
  auto q = pixels_to_tokens(query_map);      // P x 1 x Cq
  TORCH_CHECK(memory.keys.size(0) == q.size(0), "GlobalGuidance: ", q.size(0), " query pixels but ",
              memory.keys.size(0), " GCV pixels");
  // The disparity encoding tells the query where on the row it currently points (FlowFormer adds the flow
  // coordinate the same way).
  auto position = sine_encoding_1d(pixels_to_tokens(disparity).squeeze(-1), query_dim_);  // P x 1 x Cq
  auto u = apply_linear(q_, norm1_(q) + position);
  auto attended = multi_head_attention(u, memory.keys, memory.values, heads_);  // P x 1 x Cq
  auto enhanced = q + apply_linear(proj_, torch::cat({attended, q}, -1));
  enhanced = enhanced + ffn_->forward(norm2_(enhanced));
  return tokens_to_pixels(enhanced, query_map);
}

}  // namespace mlg_stereo
