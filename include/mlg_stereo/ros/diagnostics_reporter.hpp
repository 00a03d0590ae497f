// /diagnostics for the node: rate, per-stage latency, dropped and skipped frames, inference count, device,
// model and the settings in effect on the last frame. Published from a wall timer through force_update(),
// so that a bag restarted under /use_sim_time (time jumping back) does not stall it. A second status,
// "output", is diagnostic_updater's own frequency and timestamp check of the published frames (as drivers'
// TopicDiagnostic), idle and OK while nothing subscribes.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/update_functions.h>
#include <ros/node_handle.h>

#include "mlg_stereo/ros/depth_pipeline.hpp"
#include "mlg_stereo/ros/frame_settings.hpp"

namespace mlg_stereo {
namespace ros1 {

struct FrameReport {
  FrameSettings settings;              // the snapshot the frame was computed with
  double max_disparity_used = 0;       // input pixels
  double scale = 1;                    // matching scale that ran
  bool automatic_scale = false;
  int iterations_used = 0;
  bool warm_start = false;             // started from the previous frame's result
  std::string cold_reason;             // why not
  OutputDemand published;
  std::map<std::string, double> stage_ms;
  double input_age_ms = 0;             // ros::Time::now() - stamp at publication
  ros::Time stamp;                     // of the input pair (and of every output)
  double latency_ms = 0;               // arrival of the pair to the end of publication
  bool over_budget = false;            // latency_ms beyond max_latency_ms
};

struct ModelInfo {
  std::string backend, model, config, device, precision, matcher_name;
  double warmup_ms = 0;
};

class DiagnosticsReporter {
 public:
  DiagnosticsReporter(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh, const std::string& node_name);

  void set_model(const ModelInfo& info);
  void set_failed(const std::string& why);
  void set_dropped_source(std::function<std::uint64_t()> dropped);
  void set_inputs_subscribed(bool subscribed);
  void set_static_settings(const std::map<std::string, std::string>& settings);
  void set_reconfigure_notes(const std::vector<std::string>& notes);
  void record_frame(const FrameReport& report);
  void record_bad_input(const std::string& reason);
  void record_frame_without_subscriber();
  void publish_now();

 private:
  void fill(diagnostic_updater::DiagnosticStatusWrapper& status);
  void fill_output(diagnostic_updater::DiagnosticStatusWrapper& status);
  double rate_hz(const ros::WallTime& now) const;

  mutable std::mutex mutex_;
  std::mutex publish_mutex_;
  std::uint64_t budget_misses_ = 0;  // serialises publish_now (the timer thread and the node's threads)
  ModelInfo model_;
  std::string failure_;
  std::function<std::uint64_t()> dropped_;
  bool inputs_subscribed_ = false;
  std::map<std::string, std::string> static_settings_;
  std::vector<std::string> reconfigure_notes_;
  bool have_frame_ = false;
  FrameReport last_;
  std::map<std::string, double> mean_ms_;  // exponential moving averages per stage
  std::deque<ros::WallTime> recent_frames_;
  std::uint64_t inferences_ = 0;
  std::uint64_t bad_inputs_ = 0;
  std::uint64_t without_subscriber_ = 0;
  std::uint64_t frames_since_output_status_ = 0;
  std::map<std::string, std::uint64_t> published_;
  std::string last_bad_input_;

  // Expected output rate (private params diagnostic_min_rate, diagnostic_max_rate; default: any) and the
  // acceptable input age (diagnostic_min_age, diagnostic_max_age in s; default -1 .. 5 as TopicDiagnostic).
  double min_rate_ = 0, max_rate_ = 0;
  diagnostic_updater::FrequencyStatus rate_status_;
  diagnostic_updater::TimeStampStatus stamp_status_;
  diagnostic_updater::Updater updater_;
  ros::WallTimer timer_;
};

}  // namespace ros1
}  // namespace mlg_stereo
