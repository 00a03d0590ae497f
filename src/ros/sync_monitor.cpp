#include "mlg_stereo/ros/sync_monitor.hpp"

#include <cstdio>
#include <sstream>

namespace mlg_stereo {
namespace ros1 {
namespace {

std::string stamp_text(const ros::Time& t) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%u.%09u", t.sec, t.nsec);
  return buffer;
}

}  // namespace

SyncMonitor::SyncMonitor(std::vector<std::string> topics, double timeout_s, double repeat_s)
    : timeout_s_(timeout_s), repeat_s_(repeat_s) {
  for (auto& name : topics) topics_.push_back(TopicState{std::move(name), {}, {}, false});
}

void SyncMonitor::on_message(std::size_t index, const ros::Time& stamp, const ros::WallTime& now) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (index >= topics_.size()) return;
  topics_[index].last_stamp = stamp;
  topics_[index].last_arrival = now;
  topics_[index].seen = true;
}

void SyncMonitor::on_synchronized(const ros::WallTime& now) {
  std::lock_guard<std::mutex> lock(mutex_);
  last_sync_ = now;
  synced_once_ = true;
  in_episode_ = false;
}

void SyncMonitor::reset(const ros::WallTime& now) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& t : topics_) t.seen = false;
  window_start_ = now;
  synced_once_ = false;
  in_episode_ = false;
}

bool SyncMonitor::recent(const ros::WallTime& t, const ros::WallTime& now) const {
  return (now - t).toSec() < timeout_s_;
}

std::optional<SyncReport> SyncMonitor::check(const ros::WallTime& now) {
  std::lock_guard<std::mutex> lock(mutex_);
  bool flowing = false;
  for (const auto& t : topics_) flowing = flowing || (t.seen && recent(t.last_arrival, now));
  const bool synced_recently = synced_once_ && recent(last_sync_, now);
  if (!flowing || synced_recently || recent(window_start_, now)) {
    if (!flowing || synced_recently) in_episode_ = false;
    return std::nullopt;
  }
  // Inputs flow but no set formed for timeout_s: report at the start of the episode, then every repeat_s.
  if (in_episode_ && (now - last_report_).toSec() < repeat_s_) return std::nullopt;
  in_episode_ = true;
  last_report_ = now;
  return describe(now);
}

SyncReport SyncMonitor::describe(const ros::WallTime& now) const {
  SyncReport report;
  std::ostringstream silent, stamps;
  for (const auto& t : topics_) {
    const bool live = t.seen && recent(t.last_arrival, now);
    if (!live) {
      silent << (report.missing_topic ? ", " : "") << t.name;
      report.missing_topic = true;
    }
    stamps << "\n  " << t.name << ": " << (t.seen ? "last stamp " + stamp_text(t.last_stamp) : "nothing received");
  }
  std::ostringstream text;
  text << "no synchronized stereo set for " << timeout_s_ << " s while inputs arrive: ";
  if (report.missing_topic) {
    text << "no message on " << silent.str() << " (check the topic names and remappings)";
  } else {
    text << "the stamps never match (ExactTime needs identical stamps; set ~approximate_sync)";
  }
  text << stamps.str();
  report.text = text.str();
  return report;
}

}  // namespace ros1
}  // namespace mlg_stereo
