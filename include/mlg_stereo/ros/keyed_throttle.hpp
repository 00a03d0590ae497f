// Per-key log throttling: ROS_*_THROTTLE throttles per call site, which would let one kind of bad input hide
// another that goes through the same reporting function.
#pragma once

#include <map>
#include <mutex>
#include <string>

#include <ros/time.h>

namespace mlg_stereo {
namespace ros1 {

class KeyedThrottle {
 public:
  explicit KeyedThrottle(double period_s) : period_s_(period_s) {}

  // True when `key` was not let through during the last period.
  bool allow(const std::string& key, const ros::WallTime& now) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = last_.find(key);
    if (it != last_.end() && (now - it->second).toSec() < period_s_) return false;
    last_[key] = now;
    return true;
  }

 private:
  double period_s_;
  std::mutex mutex_;
  std::map<std::string, ros::WallTime> last_;
};

}  // namespace ros1
}  // namespace mlg_stereo
