// Optional per-stage wall-clock timing for benchmarks and diagnostics. A null timer costs nothing. While a
// FlopCount (network/ops/flop_counter.hpp) lives, each stage's counted operations are kept beside its time.
#pragma once

#include <chrono>
#include <map>
#include <string>

#include <torch/torch.h>

namespace mlg_stereo {

class StageTimer {
 public:
  explicit StageTimer(torch::Device device) : device_(device) { restart(); }
  void restart();
  // Adds the time since the previous mark (or restart) to `stage`. Waits for the device first, so the
  // figure belongs to this stage rather than to whichever one synchronises next.
  void mark(const std::string& stage);
  const std::map<std::string, double>& stages_ms() const { return stages_; }
  const std::map<std::string, double>& stages_flops() const { return flops_; }  // empty unless counting

 private:
  torch::Device device_;
  std::chrono::steady_clock::time_point last_;
  std::map<std::string, double> stages_;
  std::map<std::string, double> flops_;
  double last_flops_ = 0;
};

inline void mark_stage(StageTimer* timer, const std::string& stage) {
  if (timer != nullptr) timer->mark(stage);
}

}  // namespace mlg_stereo
