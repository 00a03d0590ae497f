// The MGFN's heads (architecture.md 2.7): matching features for both views, GRU context for the left view,
// and the small CNN stem whose 1/2-scale features guide the upsampling.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// conv3x3 (no bias) -> InstanceNorm (affine) -> LeakyReLU(0.01) -> conv1x1. Shared by left and right.
class ImageHeadImpl : public torch::nn::Module {
 public:
  ImageHeadImpl(int64_t in, int64_t out);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr}, desc{nullptr};
  torch::nn::InstanceNorm2d norm{nullptr};
};
TORCH_MODULE(ImageHead);

// Residual block with BatchNorm (frozen in training) -> conv3x3 to 2*Ch: hidden state and context, raw.
class ContextHeadImpl : public torch::nn::Module {
 public:
  ContextHeadImpl(int64_t in, int64_t hidden);
  torch::Tensor forward(const torch::Tensor& x);  // B x 2Ch x h x w
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, out{nullptr};
  torch::nn::BatchNorm2d norm1{nullptr}, norm2{nullptr};
};
TORCH_MODULE(ContextHead);

// IGEV's stem_2 on the left image in [-1, 1]: B x 3 x H x W -> B x 32 x H/2 x W/2.
class StemImpl : public torch::nn::Module {
 public:
  StemImpl();
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  torch::nn::InstanceNorm2d norm1{nullptr}, norm2{nullptr};
};
TORCH_MODULE(Stem);

}  // namespace mlg_stereo
