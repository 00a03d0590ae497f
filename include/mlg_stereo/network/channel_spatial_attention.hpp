// Selective-Stereo's contextual spatial attention, split in its two parts (architecture.md 5.1): the channel
// attention (CAM) re-weights the context features, the spatial attention (SAM) turns them into the map A that
// mixes the small- and large-kernel GRU branches. One instance of each is shared by all three GRU levels.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace mlg_stereo {

// CAM: sigmoid(MLP(avgpool(x)) + MLP(maxpool(x))), MLP = 1x1 C -> C/16, ReLU, 1x1 C/16 -> C, no biases.
class ChannelAttentionEnhancementImpl : public torch::nn::Module {
 public:
  static constexpr int64_t kReduction = 16;  // Selective-IGEV's ratio

  explicit ChannelAttentionEnhancementImpl(int64_t channels);
  // x: B x C x H x W -> B x C x 1 x 1 weights in (0, 1).
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d reduce_{nullptr};
  torch::nn::Conv2d expand_{nullptr};
};
TORCH_MODULE(ChannelAttentionEnhancement);

// SAM: sigmoid(Conv7x7(2 -> 1, no bias)([mean_c(x), max_c(x)])).
class SpatialAttentionExtractorImpl : public torch::nn::Module {
 public:
  static constexpr int64_t kKernel = 7;  // Selective-IGEV's kernel

  SpatialAttentionExtractorImpl();
  // x: B x C x H x W -> B x 1 x H x W map in (0, 1).
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv_{nullptr};
};
TORCH_MODULE(SpatialAttentionExtractor);

}  // namespace mlg_stereo
