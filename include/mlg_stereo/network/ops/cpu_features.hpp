// What the hand-vectorised CPU inference kernels (attention, volumes) need from the compiler and the CPU:
// GCC or Clang on x86-64 compile them with AVX2 and FMA per function, and they run only where the CPU has
// both, so the library itself still runs on any x86-64 (or other) CPU through libtorch's ops.
#pragma once

#include <torch/torch.h>

#include <vector>

#if defined(__x86_64__) && defined(__GNUC__)
#define MLG_AVX2_KERNELS 1
#define MLG_AVX2 __attribute__((target("avx2,fma")))
#define MLG_AVX512 __attribute__((target("avx512f,avx2,fma")))
#else
#define MLG_AVX2_KERNELS 0
#endif

namespace mlg_stereo {

// True when this CPU runs AVX2 and FMA instructions and the kernels were compiled (checked once).
bool cpu_has_avx2_fma();

// True when this CPU also runs AVX-512F (checked once): the attention kernel then takes 16 keys a register.
bool cpu_has_avx512f();

// True when every tensor is defined, float32 and on the CPU, and no gradient is wanted from any of them (grad
// mode off, or none requiring one; parameters keep their flag in inference mode): what every hand-written
// inference kernel needs before it reads raw float pointers.
bool cpu_float_inference(const std::vector<torch::Tensor>& tensors);

}  // namespace mlg_stereo
