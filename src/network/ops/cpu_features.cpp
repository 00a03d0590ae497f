#include "mlg_stereo/network/ops/cpu_features.hpp"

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

bool cpu_float_inference(const std::vector<torch::Tensor>& tensors) {
  for (const auto& t : tensors) {
    if (!t.defined() || !t.device().is_cpu() || t.scalar_type() != torch::kFloat) return false;
    if (torch::GradMode::is_enabled() && t.requires_grad()) return false;
  }
  return true;
}

}  // namespace mlg_stereo
