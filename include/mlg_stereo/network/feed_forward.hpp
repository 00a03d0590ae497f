// The transformer MLP of every GCV attention layer: fc1 -> exact GELU -> fc2 (architecture.md 3.4).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

class FeedForwardImpl : public torch::nn::Module {
 public:
  FeedForwardImpl(int64_t dim, int64_t hidden);
  torch::Tensor forward(const torch::Tensor& x);  // ... x dim -> ... x dim

  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(FeedForward);

}  // namespace mlg_stereo
