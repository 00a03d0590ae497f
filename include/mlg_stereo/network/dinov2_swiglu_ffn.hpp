// DINOv2's SwiGLU feed-forward of G (checkpoint keys mlp.w12, mlp.w3).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// SwiGLU (G): w12 -> halves x1, x2 -> SiLU(x1) * x2 -> w3.
class Dinov2SwigluFfnImpl : public torch::nn::Module {
 public:
  Dinov2SwigluFfnImpl(int64_t dim, int64_t hidden);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear w12{nullptr}, w3{nullptr};
};
TORCH_MODULE(Dinov2SwigluFfn);

}  // namespace mlg_stereo
