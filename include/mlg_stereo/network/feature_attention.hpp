// IGEV's FeatureAtt: image features gate a cost volume channel-wise, broadcast over disparity
// (architecture.md 3.3): cv * sigmoid(Conv1x1(LeakyReLU(BN(Conv1x1(feat))))).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

class FeatureAttentionImpl : public torch::nn::Module {
 public:
  FeatureAttentionImpl(int64_t volume_channels, int64_t feature_channels);
  // volume: B x Cv x D x H x W; feature: B x Cf x H x W. Returns the gated volume, same shape.
  torch::Tensor forward(const torch::Tensor& volume, const torch::Tensor& feature);

  torch::nn::Conv2d reduce{nullptr};  // Cf -> Cf/2, no bias
  torch::nn::BatchNorm2d bn{nullptr};
  torch::nn::Conv2d project{nullptr};  // Cf/2 -> Cv, with bias
};
TORCH_MODULE(FeatureAttention);

}  // namespace mlg_stereo
