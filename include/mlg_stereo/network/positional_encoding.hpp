// Sine encodings with log-spaced frequencies (architecture.md 3.4 "PE functions"): FlowFormer's linear bands
// repeat every 400 positions, too short for rows of ~750 positions at 1/4 scale.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// positions: any shape S (float) -> S x n, [sin(p w_j)]_{j<n/2} ++ [cos(p w_j)]_{j<n/2}, w_j = 10000^(-2j/n).
torch::Tensor sine_encoding_1d(const torch::Tensor& positions, int64_t n);

// x, y: same shape S -> S x n, [PE1D(x, n/2) ++ PE1D(y, n/2)]. n must be a multiple of 4.
torch::Tensor sine_encoding_2d(const torch::Tensor& x, const torch::Tensor& y, int64_t n);

}  // namespace mlg_stereo
