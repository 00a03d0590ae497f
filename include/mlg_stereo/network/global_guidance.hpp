// LGRU global guidance (architecture.md 5.2 steps 3-4): the looked-up local cost of every pixel becomes one
// query token that cross-attends to that pixel's L latent GCV tokens (FlowFormer's decoder
// CrossAttentionLayer with add_flow_token, the flow coordinate replaced by the disparity).
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

// K_g and V_g: P x L x Cq each, P = B*H4*W4 pixels in (b, y, x) row-major order. Computed once per frame.
struct GuidanceMemory {
  torch::Tensor keys;
  torch::Tensor values;
};

class GlobalGuidanceImpl : public torch::nn::Module {
 public:
  explicit GlobalGuidanceImpl(const ModelConfig& config);

  // gcv: P x L x C -> K_g = W_k(GCV), V_g = W_v(GCV).
  GuidanceMemory keys_values(const torch::Tensor& gcv);

  // lookup: B x lookup_channels x H4 x W4 -> q = Conv1x1(GELU(Conv1x1(lookup))): B x Cq x H4 x W4.
  torch::Tensor encode_query(const torch::Tensor& lookup);

  // lookup: B x lookup_channels x H4 x W4, disparity: B x 1 x H4 x W4 (1/4-scale px) -> E: B x Cq x H4 x W4.
  torch::Tensor forward(const torch::Tensor& lookup, const torch::Tensor& disparity, const GuidanceMemory& memory);

 private:
  int64_t query_dim_;
  int64_t heads_;
  torch::nn::Sequential query_encoder_{nullptr};
  torch::nn::LayerNorm norm1_{nullptr};
  torch::nn::LayerNorm norm2_{nullptr};
  torch::nn::Linear q_{nullptr};
  torch::nn::Linear k_{nullptr};
  torch::nn::Linear v_{nullptr};
  torch::nn::Linear proj_{nullptr};  // [a, q] (2 Cq) -> Cq
  torch::nn::Sequential ffn_{nullptr};
};
TORCH_MODULE(GlobalGuidance);

}  // namespace mlg_stereo
