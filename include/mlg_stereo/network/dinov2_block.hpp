// A DINOv2 transformer block with the official checkpoint's names, so an official state dict loads key for key
// (architecture.md 10.1).
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/dinov2_attention.hpp"
#include "mlg_stereo/network/dinov2_layer_scale.hpp"
#include "mlg_stereo/network/dinov2_mlp.hpp"
#include "mlg_stereo/network/dinov2_swiglu_ffn.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

// x += ls1 * attn(norm1(x)); x += ls2 * mlp(norm2(x)). LayerNorm eps 1e-6 as in DINOv2.
class Dinov2BlockImpl : public torch::nn::Module {
 public:
  explicit Dinov2BlockImpl(const VitConfig& config);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  Dinov2Attention attn{nullptr};
  Dinov2LayerScale ls1{nullptr}, ls2{nullptr};
  Dinov2Mlp mlp{nullptr};          // exactly one of mlp / swiglu is set; both register as "mlp"
  Dinov2SwigluFfn swiglu{nullptr};
};
TORCH_MODULE(Dinov2Block);

}  // namespace mlg_stereo
