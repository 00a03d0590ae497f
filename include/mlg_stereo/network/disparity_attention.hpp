// Disparity attention of a Bidirectional Attention Block (architecture.md 3.4 (a), FlowFormer's
// SelfAttentionLayer): per pixel, self-attention over its L latent tokens.
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/feed_forward.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class DisparityAttentionImpl : public torch::nn::Module {
 public:
  explicit DisparityAttentionImpl(const ModelConfig& config);
  // x: P x L x C -> P x L x C. x += proj(MHA(LN1(x))); x += FFN(LN2(x)).
  torch::Tensor forward(const torch::Tensor& x);

  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, proj{nullptr};
  FeedForward ffn{nullptr};  // C -> C -> C
  int64_t heads;
};
TORCH_MODULE(DisparityAttention);

}  // namespace mlg_stereo
