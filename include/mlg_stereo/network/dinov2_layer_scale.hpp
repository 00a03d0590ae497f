// DINOv2's LayerScale (checkpoint key ls1.gamma / ls2.gamma).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// LayerScale: a learned per-channel gain on each residual branch.
class Dinov2LayerScaleImpl : public torch::nn::Module {
 public:
  explicit Dinov2LayerScaleImpl(int64_t dim, double init = 1.0);
  torch::Tensor forward(const torch::Tensor& x) { return x * gamma; }
  torch::Tensor gamma;
};
TORCH_MODULE(Dinov2LayerScale);

}  // namespace mlg_stereo
