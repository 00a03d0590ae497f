// ConvTranspose2d with kernel 4, stride 2, padding 1 (it exactly doubles H and W: the disparity upsampler and
// the initial disparity's spx) as four 2x2 convolutions, one per output parity, interleaved. libtorch 1.13
// runs transposed convolutions on the CPU through slow_conv_transpose2d: the upsampler's last one (64 -> 9
// channels, 240 x 320 in) took 37.9 ms against 24.8 ms this way, a 32 -> 32 one at 120 x 160 16.2 against 5.6.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// conv_transpose2d(x, weight, bias, stride 2, padding 1); weight Cin x Cout x 4 x 4. Gradients flow as usual.
torch::Tensor doubling_transposed_conv2d(const torch::Tensor& x, const torch::Tensor& weight,
                                         const torch::Tensor& bias = {});

// layer->forward(x) (the holder is a shared pointer: passed by value), through doubling_transposed_conv2d on the CPU when the layer is k4 s2 p1 (no groups,
// dilation or output padding).
torch::Tensor apply_transposed_conv2d(torch::nn::ConvTranspose2d layer, const torch::Tensor& x);

}  // namespace mlg_stereo
