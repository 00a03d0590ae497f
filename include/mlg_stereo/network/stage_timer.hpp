// Optional per-stage wall-clock timing for benchmarks and diagnostics. A null timer costs nothing.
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

 private:
  torch::Device device_;
  std::chrono::steady_clock::time_point last_;
  std::map<std::string, double> stages_;
};

inline void mark_stage(StageTimer* timer, const std::string& stage) {
  if (timer != nullptr) timer->mark(stage);
}

}  // namespace mlg_stereo
