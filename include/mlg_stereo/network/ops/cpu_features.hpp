// What the hand-vectorised CPU inference kernels (attention, volumes) need: the instruction sets
// (common/cpu_isa.hpp) and tensors they can read as raw floats.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "mlg_stereo/common/cpu_isa.hpp"  // MLG_AVX2 / MLG_AVX512, cpu_has_avx2_fma(), cpu_has_avx512f()

namespace mlg_stereo {

// True when every tensor is defined, float32 and on the CPU, and no gradient is wanted from any of them (grad
// mode off, or none requiring one; parameters keep their flag in inference mode): what every hand-written
// inference kernel needs before it reads raw float pointers.
bool cpu_float_inference(const std::vector<torch::Tensor>& tensors);

}  // namespace mlg_stereo
