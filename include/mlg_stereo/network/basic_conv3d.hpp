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

 private:
  // Float32 CPU inference in eval mode: the BatchNorm folded into the convolution's weight and bias (one pass
  // less over the volume), made again whenever a parameter or running statistic has changed since.
  struct Folded {
    torch::Tensor weight, bias;
    std::vector<int64_t> versions;  // version and storage of conv.weight, bn.weight, bn.bias, bn's statistics
  };
  const Folded& folded();

  int64_t stride_ = 1, padding_ = 1;
  Folded folded_;
};
TORCH_MODULE(BasicConv3d);

// torch::conv3d (cubic stride and padding, no dilation or groups). For CPU inference in float32 it calls
// oneDNN directly: libtorch 1.13 sends small volumes (batch 1, N C D H <= 20480, kernels <= 3) to its
// reference loop slow_conv3d, 5-8x slower (32 x 12 x 30 x 40 by 3x3x3: 27.9 -> 3.8 ms); where the operator
// check found that call wrong, libtorch's conv3d with oneDNN off.
torch::Tensor fast_conv3d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias = {},
                          int64_t stride = 1, int64_t padding = 0);

// conv_transpose3d(x, weight, stride, padding) with a cubic kernel (Cin x Cout x k x k x k), no bias: on the CPU
// the project's kernel for k4 s2 p1 (doubling_transposed_conv), else libtorch's operator, or where the operator
// check found that wrong, transposed_conv3d_by_convolution. Gradients flow.
torch::Tensor transposed_conv3d(const torch::Tensor& x, const torch::Tensor& weight, int64_t stride, int64_t padding);

}  // namespace mlg_stereo
