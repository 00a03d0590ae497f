#include "mlg_stereo/network/cpu_features.hpp"

namespace mlg_stereo {

bool cpu_has_avx2_fma() {
#if MLG_AVX2_KERNELS
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
#else
  return false;
#endif
}

}  // namespace mlg_stereo
