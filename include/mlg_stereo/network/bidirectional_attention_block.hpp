// Bidirectional Attention Block (architecture.md 3.4, [P] order disparity -> spatial): self-attention over
// each pixel's L latent tokens, then Twins LSA and GSA over the H4 x W4 grid of each latent slot.
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/disparity_attention.hpp"
#include "mlg_stereo/network/global_subsampled_attention.hpp"
#include "mlg_stereo/network/locally_grouped_attention.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class BidirectionalAttentionBlockImpl : public torch::nn::Module {
 public:
  explicit BidirectionalAttentionBlockImpl(const ModelConfig& config);
  // s: (B*H*W) x L x C, pixels row-major per batch element; feature: f_{l,1} as B x H x W x dim.
  // Returns (B*H*W) x L x C.
  torch::Tensor forward(const torch::Tensor& s, const torch::Tensor& feature);

  DisparityAttention disparity_attention{nullptr};
  LocallyGroupedAttention local_attention{nullptr};
  GlobalSubsampledAttention global_attention{nullptr};
};
TORCH_MODULE(BidirectionalAttentionBlock);

}  // namespace mlg_stereo
