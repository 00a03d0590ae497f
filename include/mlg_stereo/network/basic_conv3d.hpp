// IGEV's BasicConv for cost volumes: a 3-D convolution (or transposed convolution) without bias, optionally
// followed by BatchNorm3d and LeakyReLU(0.01) (architecture.md 3.3).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

struct BasicConv3dOptions {
  int64_t in_channels = 0, out_channels = 0;
  int64_t kernel = 3, stride = 1, padding = 1;
  bool transposed = false;  // ConvTranspose3d instead of Conv3d
  bool norm_and_activation = true;
};

class BasicConv3dImpl : public torch::nn::Module {
 public:
  explicit BasicConv3dImpl(const BasicConv3dOptions& options);
  torch::Tensor forward(const torch::Tensor& x);  // N x Cin x D x H x W -> N x Cout x D' x H' x W'

  torch::nn::Conv3d conv{nullptr};               // exactly one of conv / deconv is set; both register as "conv"
  torch::nn::ConvTranspose3d deconv{nullptr};
  torch::nn::BatchNorm3d bn{nullptr};            // null without norm_and_activation
};
TORCH_MODULE(BasicConv3d);

}  // namespace mlg_stereo
