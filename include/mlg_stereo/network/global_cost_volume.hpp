// The global branch of the LGCV (architecture.md 3.4): every pixel's GAPC row (G x W4, all disparities) is
// patch-embedded, compressed into L latent tokens S0, refined by n_BAB Bidirectional Attention Blocks, and
// S + S0 is the GCV.
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/bidirectional_attention_block.hpp"
#include "mlg_stereo/network/gapc_patch_embedding.hpp"
#include "mlg_stereo/network/latent_cross_attention.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class GlobalCostVolumeImpl : public torch::nn::Module {
 public:
  explicit GlobalCostVolumeImpl(const ModelConfig& config);
  // gapc: B x G x W4 x H4 x W4; left_quarter: f_{l,1}, B x dim x H4 x W4. Returns (B*H4*W4) x L x C, pixels
  // row-major per batch element. The embedding and compression run chunk_pixels pixels at a time, so only
  // one chunk's W4-long token sequences are alive; the result does not depend on chunk_pixels.
  torch::Tensor forward(const torch::Tensor& gapc, const torch::Tensor& left_quarter, int64_t chunk_pixels = 16384);
  // S0 alone: (B*H4*W4) x L x C.
  torch::Tensor compress(const torch::Tensor& gapc, int64_t chunk_pixels = 16384);

  GapcPatchEmbedding patch_embedding{nullptr};
  LatentCrossAttention latent_encoder{nullptr};
  torch::nn::ModuleList blocks{nullptr};  // n_BAB BidirectionalAttentionBlock
};
TORCH_MODULE(GlobalCostVolume);

}  // namespace mlg_stereo
