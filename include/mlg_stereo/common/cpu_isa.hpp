// Which vector instructions this build can compile per function and this CPU runs, for the hand-vectorised
// kernels (the network's attention and volumes, the guided upsampling): GCC or Clang on x86-64 compile them
// with AVX2 / AVX-512 per function, and they run only where the CPU has the instructions, so the library
// itself still runs on any x86-64 (or other) CPU through the portable code. No libtorch, no OpenCV.
#pragma once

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

}  // namespace mlg_stereo
