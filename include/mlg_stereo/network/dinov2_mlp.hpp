// DINOv2's MLP feed-forward of S, B and L (checkpoint keys mlp.fc1, mlp.fc2).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// fc1 -> exact GELU -> fc2 (S, B, L).
class Dinov2MlpImpl : public torch::nn::Module {
 public:
  Dinov2MlpImpl(int64_t dim, int64_t hidden);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(Dinov2Mlp);

}  // namespace mlg_stereo
