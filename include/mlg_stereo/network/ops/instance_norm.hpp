// Instance normalisation for inference on channels-last CPU tensors. libtorch 1.13 runs instance_norm on a
// channels-last tensor through a strided path: 4.9-5.7 ms for the stem's 2 x 32 x 120 x 160 (the live
// settings' 320x240 frame; the same tensor in NCHW order 1.0 ms), twice a frame, plus the other norms of the
// feature network. This reads the rows of C values channels-last stores: one pass for the statistics, one to
// normalise.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// norm->forward(x), as torch::nn::InstanceNorm2d computes it (each image's channel to zero mean and unit
// variance over H x W with norm's eps, then its affine weight and bias where it has them, no running
// statistics), in fp32 whatever x's type (bf16 from the CPU autocast included, as the package's autocast
// registration gives). Runs the kernel for channels-last float or bf16 CPU tensors without a gradient, and
// norm->forward (in fp32) otherwise.
// (The holder is a shared pointer: passed by value.)
torch::Tensor instance_norm_2d(torch::nn::InstanceNorm2d norm, const torch::Tensor& x);

// The kernel itself, for tests: x B x C x H x W, float or bf16, channels-last and on the CPU; weight and bias
// C floats or undefined. Returns fp32, channels-last.
torch::Tensor channels_last_instance_norm(const torch::Tensor& x, const torch::Tensor& weight,
                                          const torch::Tensor& bias, double eps);

}  // namespace mlg_stereo
