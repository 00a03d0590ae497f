// `mlg_stereo bench --kernels`: the throughput (GFLOP/s) these cores achieve on the operator kinds the
// network spends its time in, in fp32 and bf16 (where the CPU runs it) and in the default and channels-last
// memory orders: what a stage's FLOPs can cost at best, and which precision and order pays.
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/common/json.hpp"

namespace mlg_stereo::cli {

// Prints one line per kernel, precision and order; returns the same as a JSON array.
JsonValue run_kernel_bench(const torch::Device& device, int64_t runs);

}  // namespace mlg_stereo::cli
