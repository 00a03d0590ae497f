// nn::Linear's forward for inference on many rows, through oneDNN. libtorch 1.13 runs Linear on OpenBLAS,
// which runs single-threaded beside libtorch's own threads (common/cpu_threads.hpp), and a tall, thin product
// (76800 x 32 by 32 x 32) ran there at a third of the speed of oneDNN's 1x1 convolution on 2 cores. The rows
// are viewed as a channels-last image, so neither the input nor the output is copied.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// Rows at which the convolution route starts to pay (measured: 76800 rows 2.1 -> 0.7 ms).
constexpr int64_t kLinearConvolutionRows = 4096;

// x: ... x in -> ... x out, equal to layer->forward(x). Takes the oneDNN route only on the CPU, in float32,
// without gradients, for at least kLinearConvolutionRows rows; otherwise calls layer->forward.
torch::Tensor apply_linear(const torch::nn::Linear& layer, const torch::Tensor& x);

}  // namespace mlg_stereo
