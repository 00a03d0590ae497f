// Inference kernels for two steps of the local cost volume whose libtorch form is far from what the CPU can
// do (640x480, tiny_fast, 2 cores, measured in the same process):
// - GAPC and APC: the batched matmul has an inner size of 4 (channels per group), so it writes a W x W
//   matrix per row and group at memory speed, and the shear to disparity indexing (gather, mask, permute)
//   then passes over that 66 MB three more times: 70-80 ms. Computed directly in GAPC's own layout,
//   accumulating the group's channels in registers: 27-33 ms.
// - The initial disparity's classifier, a 3x3x3 convolution from G channels to one: oneDNN runs one output
//   channel at about 15 GFLOP/s (25-31 ms at G = 8, D4 = 48); a direct loop over output rows, vectorised
//   along W: 15 ms.
// Float32 on an x86-64 CPU with AVX2 and FMA, no gradient; the callers fall back to libtorch otherwise.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "mlg_stereo/network/correlation.hpp"

namespace mlg_stereo {

// True when the kernels below can run on these tensors: float32 on the CPU, no gradient wanted (grad mode off
// or no tensor requiring one), and a CPU with AVX2 and FMA.
bool cpu_volume_kernels_apply(const std::vector<torch::Tensor>& tensors);

// correlation_volumes(left, right, groups) for B x C x H x W inputs (any strides): GAPC B x G x W x H x W and
// APC B x H x W x W.
CorrelationVolumes direct_correlation_volumes(const torch::Tensor& left, const torch::Tensor& right, int64_t groups);

// conv3d(x, weight, no bias, stride 1, padding 1) for x N x C x D x H x W and weight 1 x C x 3 x 3 x 3:
// N x 1 x D x H x W.
torch::Tensor one_channel_conv3d(const torch::Tensor& x, const torch::Tensor& weight);

}  // namespace mlg_stereo
