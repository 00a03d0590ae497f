// Perceiver-style latent compression of a pixel's GAPC tokens (architecture.md 3.4, after FlowFormer's
// CostPerceiverEncoder input layer): L learnable latent queries attend to the T tokens.
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/feed_forward.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class LatentCrossAttentionImpl : public torch::nn::Module {
 public:
  explicit LatentCrossAttentionImpl(const ModelConfig& config);
  // tokens: N x T x 2Ce -> S0, N x L x C.
  //   S = Q + proj(MHA(q(LN1(Q)), k(tokens), v(tokens))); S = S + FFN(LN2(S)).
  torch::Tensor forward(const torch::Tensor& tokens);

  torch::Tensor latents;  // Q: L x C, N(0, 1) initialised, shared by all pixels
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, proj{nullptr};
  FeedForward ffn{nullptr};  // C -> C -> C
  int64_t heads;
};
TORCH_MODULE(LatentCrossAttention);

}  // namespace mlg_stereo
