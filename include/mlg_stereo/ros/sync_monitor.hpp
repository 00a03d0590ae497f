// Explains a silent node: tracks when each input last arrived and when the last synchronized set formed, and
// produces one log message per episode in which inputs flow but no set forms (plus a reminder every
// `repeat_s`), naming the silent topics, or the topics and their stamps when they all flow but never match.
#pragma once

#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <ros/time.h>

namespace mlg_stereo {
namespace ros1 {

struct SyncReport {
  bool missing_topic = false;  // some input never arrives (vs. all arrive with stamps that never match)
  std::string text;
};

class SyncMonitor {
 public:
  SyncMonitor(std::vector<std::string> topics, double timeout_s, double repeat_s = 30.0);

  // Thread-safe; `index` follows the order of `topics`.
  void on_message(std::size_t index, const ros::Time& stamp, const ros::WallTime& now);
  void on_synchronized(const ros::WallTime& now);
  void reset(const ros::WallTime& now);  // inputs (re)subscribed: start a fresh observation window

  std::optional<SyncReport> check(const ros::WallTime& now);

 private:
  struct TopicState {
    std::string name;
    ros::Time last_stamp;
    ros::WallTime last_arrival;
    bool seen = false;
  };
  bool recent(const ros::WallTime& t, const ros::WallTime& now) const;
  SyncReport describe(const ros::WallTime& now) const;

  std::mutex mutex_;
  std::vector<TopicState> topics_;
  double timeout_s_;
  double repeat_s_;
  ros::WallTime window_start_;
  ros::WallTime last_sync_;
  bool synced_once_ = false;
  bool in_episode_ = false;
  ros::WallTime last_report_;
};

}  // namespace ros1
}  // namespace mlg_stereo
