// DINOv2's patch embedding (checkpoint key patch_embed.proj).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// Non-overlapping patch_size x patch_size convolution: N x 3 x h x w -> N x (h/p * w/p) x D.
class Dinov2PatchEmbedImpl : public torch::nn::Module {
 public:
  Dinov2PatchEmbedImpl(int64_t patch_size, int64_t dim);
  torch::Tensor forward(const torch::Tensor& images);
  torch::nn::Conv2d proj{nullptr};
};
TORCH_MODULE(Dinov2PatchEmbed);

}  // namespace mlg_stereo
