#include "mlg_stereo/network/ops/cpu_features.hpp"

namespace mlg_stereo {

bool cpu_float_inference(const std::vector<torch::Tensor>& tensors) {
  for (const auto& t : tensors) {
    if (!t.defined() || !t.device().is_cpu() || t.scalar_type() != torch::kFloat) return false;
    if (torch::GradMode::is_enabled() && t.requires_grad()) return false;
  }
  return true;
}

}  // namespace mlg_stereo
