// DINOv2's building blocks with the official checkpoint's names (patch_embed.proj, attn.qkv, attn.proj,
// ls1.gamma, mlp.fc1/fc2 or mlp.w12/w3), so an official state dict loads key for key (architecture.md 10.1).
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

// Non-overlapping patch_size x patch_size convolution: N x 3 x h x w -> N x (h/p * w/p) x D.
class Dinov2PatchEmbedImpl : public torch::nn::Module {
 public:
  Dinov2PatchEmbedImpl(int64_t patch_size, int64_t dim);
  torch::Tensor forward(const torch::Tensor& images);
  torch::nn::Conv2d proj{nullptr};
};
TORCH_MODULE(Dinov2PatchEmbed);

// Pre-norm multi-head self-attention with fused q, k, v rows (ordered q, k, v).
class Dinov2AttentionImpl : public torch::nn::Module {
 public:
  Dinov2AttentionImpl(int64_t dim, int64_t heads);
  torch::Tensor forward(const torch::Tensor& x);  // N x T x D -> N x T x D
  int64_t heads;
  torch::nn::Linear qkv{nullptr}, proj{nullptr};
};
TORCH_MODULE(Dinov2Attention);

// LayerScale: a learned per-channel gain on each residual branch.
class Dinov2LayerScaleImpl : public torch::nn::Module {
 public:
  explicit Dinov2LayerScaleImpl(int64_t dim, double init = 1.0);
  torch::Tensor forward(const torch::Tensor& x) { return x * gamma; }
  torch::Tensor gamma;
};
TORCH_MODULE(Dinov2LayerScale);

// fc1 -> exact GELU -> fc2 (S, B, L).
class Dinov2MlpImpl : public torch::nn::Module {
 public:
  Dinov2MlpImpl(int64_t dim, int64_t hidden);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(Dinov2Mlp);

// SwiGLU (G): w12 -> halves x1, x2 -> SiLU(x1) * x2 -> w3.
class Dinov2SwigluFfnImpl : public torch::nn::Module {
 public:
  Dinov2SwigluFfnImpl(int64_t dim, int64_t hidden);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear w12{nullptr}, w3{nullptr};
};
TORCH_MODULE(Dinov2SwigluFfn);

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
