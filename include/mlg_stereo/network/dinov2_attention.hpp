// DINOv2's self-attention (checkpoint keys attn.qkv, attn.proj).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// Pre-norm multi-head self-attention with fused q, k, v rows (ordered q, k, v).
class Dinov2AttentionImpl : public torch::nn::Module {
 public:
  Dinov2AttentionImpl(int64_t dim, int64_t heads);
  torch::Tensor forward(const torch::Tensor& x);  // N x T x D -> N x T x D
  int64_t heads;
  torch::nn::Linear qkv{nullptr}, proj{nullptr};
};
TORCH_MODULE(Dinov2Attention);

}  // namespace mlg_stereo
