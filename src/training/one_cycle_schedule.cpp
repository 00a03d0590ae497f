#include "mlg_stereo/training/one_cycle_schedule.hpp"

#include <algorithm>

namespace mlg_stereo {

double OneCycleSchedule::learning_rate(int64_t step) const {
  const double initial = max_lr / div_factor;
  const double final_lr = initial / final_div_factor;
  // torch's phase ends: warm-up ends at pct_start * total - 1, decay at total - 1.
  const double warm_end = pct_start * static_cast<double>(total_steps) - 1.0;
  const double last = static_cast<double>(total_steps) - 1.0;
  const double s = std::min(static_cast<double>(std::max<int64_t>(step, 0)), last);
  if (s <= warm_end) {
    const double pct = warm_end > 0.0 ? s / warm_end : 1.0;
    return initial + pct * (max_lr - initial);
  }
  const double pct = last > warm_end ? (s - warm_end) / (last - warm_end) : 1.0;
  return max_lr + pct * (final_lr - max_lr);
}

}  // namespace mlg_stereo
