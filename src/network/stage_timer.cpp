#include "mlg_stereo/network/stage_timer.hpp"

#include "mlg_stereo/network/ops/flop_counter.hpp"

namespace mlg_stereo {

void StageTimer::restart() {
  stages_.clear();
  flops_.clear();
  last_flops_ = flops_counted();
  last_ = std::chrono::steady_clock::now();
}

void StageTimer::mark(const std::string& stage) {
  if (device_.is_cuda()) torch::cuda::synchronize(device_.index() < 0 ? 0 : device_.index());
  const auto now = std::chrono::steady_clock::now();
  stages_[stage] += std::chrono::duration<double, std::milli>(now - last_).count();
  last_ = now;
  if (counting_flops()) {
    const double total = flops_counted();
    flops_[stage] += total - last_flops_;
    last_flops_ = total;
  }
}

}  // namespace mlg_stereo
