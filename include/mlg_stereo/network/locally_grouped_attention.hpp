// Twins LSA with left-image context (architecture.md 3.4 (b), FlowFormer's LocallyGroupedAttnRPEContext):
// self-attention inside non-overlapping ws x ws windows; queries and keys see [x ; context] plus an in-window
// 2-D sine encoding, values see x only.
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/feed_forward.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class LocallyGroupedAttentionImpl : public torch::nn::Module {
 public:
  explicit LocallyGroupedAttentionImpl(const ModelConfig& config);
  // x: B x L x H x W x C (H, W multiples of ws); feature: f_{l,1} as B x H x W x dim. Returns x's shape.
  // x += attend(LN1(x), feature); x += MLP(LN2(x)).
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& feature);
  // The attention branch alone (after proj), on already normalised x.
  torch::Tensor attend(const torch::Tensor& x, const torch::Tensor& feature);

  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Linear context_proj{nullptr};  // dim -> Cctx, this layer's own
  torch::nn::Linear q{nullptr}, k{nullptr};  // C + Cctx -> C
  torch::nn::Linear v{nullptr}, proj{nullptr};
  FeedForward mlp{nullptr};  // C -> ratio*C -> C
  int64_t heads, window;
};
TORCH_MODULE(LocallyGroupedAttention);

}  // namespace mlg_stereo
