#include "mlg_stereo/common/cpu_isa.hpp"

namespace mlg_stereo {

bool cpu_has_avx2_fma() {
#if MLG_AVX2_KERNELS
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
#else
  return false;
#endif
}

bool cpu_has_avx512f() {
#if MLG_AVX2_KERNELS
  static const bool has = cpu_has_avx2_fma() && __builtin_cpu_supports("avx512f");
  return has;
#else
  return false;
#endif
}

}  // namespace mlg_stereo
