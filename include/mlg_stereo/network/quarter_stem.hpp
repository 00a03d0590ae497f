// IGEV's stem_4 and its fusion into the 1/4-scale matching features (IGEV core/igev_stereo.py: stem_4,
// conv, desc). architecture.md (assumption 9) drops it; ModelConfig::stem4_channels > 0 brings it back.
// Why: the MGFN's finest ViT tokens sit on a 1/16 grid, so its 1/4 features carry little pixel-level
// texture; a `tiny` trained from scratch without this learnt the mean disparity and no matching in its first
// 360 steps (its output did not change with a constant shift of 4..30 px). Shared by left and right.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

class QuarterStemImpl : public torch::nn::Module {
 public:
  QuarterStemImpl(int64_t channels, int64_t feature_dim);
  // feature: B x dim x H/4 x W/4 (an image head's output); stem2x: B x 32 x H/2 x W/2 -> B x dim x H/4 x W/4.
  torch::Tensor forward(const torch::Tensor& feature, const torch::Tensor& stem2x);

  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, fuse{nullptr}, desc{nullptr};
  torch::nn::InstanceNorm2d norm1{nullptr}, norm2{nullptr}, fuse_norm{nullptr};
};
TORCH_MODULE(QuarterStem);

}  // namespace mlg_stereo
