// The DINOv2 ViT/14 that the MGFN shares between its window and full-image passes. Parameter names follow
// the official checkpoints (cls_token, pos_embed, mask_token, register_tokens, patch_embed, blocks.N, norm).
#pragma once

#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/constant_cache.hpp"
#include "mlg_stereo/network/dinov2_block.hpp"
#include "mlg_stereo/network/dinov2_patch_embed.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class VisionTransformerImpl : public torch::nn::Module {
 public:
  explicit VisionTransformerImpl(const VitConfig& config);

  // images: N x 3 x h x w with h, w multiples of the patch size. Returns, for each requested 0-based block,
  // its output after the final LayerNorm without the CLS/register tokens: N x D x h/14 x w/14.
  std::vector<torch::Tensor> forward_features(const torch::Tensor& images, const std::vector<int64_t>& blocks);

  // Position embeddings for a rows x cols token grid: 1 x (1 + rows*cols) x D, interpolated from the stored
  // grid as official DINOv2 does. Cached per grid while pos_embed is frozen; the cache is cleared by
  // clear_cache() (call after loading weights).
  torch::Tensor position_embedding(int64_t rows, int64_t cols);
  void clear_cache();

  const VitConfig& config() const { return config_; }

  torch::Tensor cls_token, pos_embed, mask_token, register_tokens;
  Dinov2PatchEmbed patch_embed{nullptr};
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::LayerNorm norm{nullptr};

 private:
  torch::Tensor interpolate_grid(int64_t rows, int64_t cols);
  torch::Tensor embed(const torch::Tensor& images);  // N x (1 + R + hw) x D

  VitConfig config_;
  ConstantCache positions_;  // per token grid, device and dtype
};
TORCH_MODULE(VisionTransformer);

}  // namespace mlg_stereo
