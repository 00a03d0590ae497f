// Transposed convolutions with kernel 4, stride 2, padding 1 (they exactly double every spatial size: the
// hourglass's up-sampling in 3-D, the disparity upsampler and the initial disparity's spx in 2-D) as one
// 2 x ... x 2 convolution per output parity, interleaved. libtorch 1.13 runs transposed convolutions on the
// CPU through slow_conv_transpose2d/3d: the hourglass's last 3-D one at 640x480 (16 -> 8 channels,
// 24 x 60 x 80 in) took 203 ms against 35 ms this way; the upsampler's 2-D 64 -> 9 at 240 x 320 37.9 against
// 24.8 ms, a 32 -> 32 one at 120 x 160 16.2 against 5.6 ms.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// 2-D layers with fewer output channels than this run as one 3x3 convolution and a pixel shuffle.
constexpr int64_t kShuffledBelowOutputChannels = 16;

// conv_transpose{2,3}d(x, weight, bias, stride 2, padding 1) for N x C x H x W or N x C x D x H x W and a
// kernel of 4 in every spatial dimension (weight Cin x Cout x 4 x 4 [x 4]). Gradients flow as usual.
torch::Tensor doubling_transposed_conv(const torch::Tensor& x, const torch::Tensor& weight,
                                       const torch::Tensor& bias = {});

// conv_transpose2d(x, weight, bias, stride s, padding 0) for a kernel of s x s (weight Cin x Cout x s x s):
// the output patches do not overlap, so it is a 1x1 convolution to Cout s² channels and a pixel shuffle.
// libtorch 1.13 runs it through slow_conv_transpose2d: the feature fusion's 48 -> 48, s = 2, on 2 x 60 x 80
// took about 4.8 ms a call. Gradients flow as usual.
torch::Tensor patch_transposed_conv2d(const torch::Tensor& x, const torch::Tensor& weight,
                                      const torch::Tensor& bias = {});

// layer->forward(x) (the holder is a shared pointer: passed by value), on the CPU through
// doubling_transposed_conv when the layer is k4 s2 p1, or patch_transposed_conv2d when its square kernel
// equals its stride and it has no padding (either: no groups, dilation or output padding).
torch::Tensor apply_transposed_conv2d(torch::nn::ConvTranspose2d layer, const torch::Tensor& x);

}  // namespace mlg_stereo
