#include "mlg_stereo/network/stage_timer.hpp"

namespace mlg_stereo {

void StageTimer::restart() {
  stages_.clear();
  last_ = std::chrono::steady_clock::now();
}

void StageTimer::mark(const std::string& stage) {
  if (device_.is_cuda()) torch::cuda::synchronize(device_.index() < 0 ? 0 : device_.index());
  const auto now = std::chrono::steady_clock::now();
  stages_[stage] += std::chrono::duration<double, std::milli>(now - last_).count();
  last_ = now;
}

}  // namespace mlg_stereo
