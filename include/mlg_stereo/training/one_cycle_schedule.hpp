// The one-cycle learning-rate schedule of IGEV/Selective-IGEV (torch OneCycleLR, anneal_strategy "linear",
// cycle_momentum off): linear warm-up from max_lr / div_factor to max_lr over the first pct_start of
// total_steps, then linear decay to max_lr / div_factor / final_div_factor at step total_steps - 1.
#pragma once

#include <cstdint>

namespace mlg_stereo {

struct OneCycleSchedule {
  double max_lr = 2e-4;
  int64_t total_steps = 100;  // IGEV: num_steps + 100
  double pct_start = 0.01;
  double div_factor = 25.0;
  double final_div_factor = 1e4;

  // Learning rate for 0-based step; steps past the end keep the final rate.
  double learning_rate(int64_t step) const;
};

}  // namespace mlg_stereo
