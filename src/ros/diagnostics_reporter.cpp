#include "mlg_stereo/ros/diagnostics_reporter.hpp"

#include <iomanip>
#include <limits>
#include <sstream>

#include <diagnostic_msgs/DiagnosticStatus.h>

namespace mlg_stereo {
namespace ros1 {
namespace {

constexpr double kRateWindowS = 5.0;
constexpr double kMeanWeight = 0.1;  // exponential moving average: about the last ten frames

double private_param(const ros::NodeHandle& nh, const char* name, double fallback) {
  double v = fallback;
  nh.param(name, v, fallback);
  return v;
}

std::string fixed(double v, int digits = 2) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// Every table setting under its parameter name, then what the frame made of them.
void add_settings(diagnostic_updater::DiagnosticStatusWrapper& st, const FrameReport& f) {
  for (const auto* table : {&match_setting_table(), &output_setting_table()}) {
    for (const SettingInfo& row : *table) {
      const double v = setting_value(f.settings, row.name);
      const std::string& key = row.name;  // as the parameter is named (units: the .cfg, docs/ros.md)
      st.add(key, v == 0.0 && !row.zero.empty() ? row.zero : format_setting(row, v));  // 0 as "off" / "auto"
    }
  }
  st.add("iterations used by backend", f.iterations_used);
  st.add("last frame started", f.warm_start ? std::string("warm (previous frame's result)") : "cold: " + f.cold_reason);
  st.add("max_disparity used (input px)", fixed(f.max_disparity_used, 1));
  st.add("matching scale used", fixed(f.scale, 3) + (f.automatic_scale ? " (auto: fits the trained range)" : ""));
  st.add("latency (ms, arrival to publication)", fixed(f.latency_ms, 1));
}

}  // namespace

DiagnosticsReporter::DiagnosticsReporter(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh,
                                         const std::string& node_name)
    : min_rate_(private_param(private_nh, "diagnostic_min_rate", 0.0)),
      max_rate_(private_param(private_nh, "diagnostic_max_rate", std::numeric_limits<double>::infinity())),
      rate_status_(diagnostic_updater::FrequencyStatusParam(&min_rate_, &max_rate_, 0.1, 5), "output rate"),
      stamp_status_(diagnostic_updater::TimeStampStatusParam(private_param(private_nh, "diagnostic_min_age", -1.0),
                                                             private_param(private_nh, "diagnostic_max_age", 5.0)),
                    "output timestamps"),
      updater_(nh, private_nh, node_name) {
  updater_.setHardwareID("none");
  for (const char* output : {"disparity", "depth", "points2", "confidence"}) published_[output] = 0;
  updater_.add("stereo_depth", this, &DiagnosticsReporter::fill);
  updater_.add("output", this, &DiagnosticsReporter::fill_output);
  double period = 1.0;
  private_nh.param("diagnostic_period", period, 1.0);
  ros::NodeHandle timer_nh(nh);
  timer_ = timer_nh.createWallTimer(ros::WallDuration(period > 0 ? period : 1.0),
                                    [this](const ros::WallTimerEvent&) { publish_now(); });
}

void DiagnosticsReporter::set_model(const ModelInfo& info) {
  std::lock_guard<std::mutex> lock(mutex_);
  model_ = info;  // the hardware id is set from it on the publishing thread (publish_now), never from here
}

void DiagnosticsReporter::set_failed(const std::string& why) {
  std::lock_guard<std::mutex> lock(mutex_);
  failure_ = why;
}

void DiagnosticsReporter::set_dropped_source(std::function<std::uint64_t()> dropped) {
  std::lock_guard<std::mutex> lock(mutex_);
  dropped_ = std::move(dropped);
}

void DiagnosticsReporter::set_inputs_subscribed(bool subscribed) {
  std::lock_guard<std::mutex> lock(mutex_);
  inputs_subscribed_ = subscribed;
}

void DiagnosticsReporter::set_static_settings(const std::map<std::string, std::string>& settings) {
  std::lock_guard<std::mutex> lock(mutex_);
  static_settings_ = settings;
}

void DiagnosticsReporter::set_reconfigure_notes(const std::vector<std::string>& notes) {
  std::lock_guard<std::mutex> lock(mutex_);
  reconfigure_notes_ = notes;
}

void DiagnosticsReporter::record_frame(const FrameReport& report) {
  std::lock_guard<std::mutex> lock(mutex_);
  const ros::WallTime now = ros::WallTime::now();
  recent_frames_.push_back(now);
  while (!recent_frames_.empty() && (now - recent_frames_.front()).toSec() > kRateWindowS) recent_frames_.pop_front();
  for (const auto& [stage, ms] : report.stage_ms) {
    auto it = mean_ms_.find(stage);
    if (it == mean_ms_.end()) mean_ms_[stage] = ms;
    else it->second += kMeanWeight * (ms - it->second);
  }
  ++inferences_;
  budget_misses_ += report.over_budget;
  published_["disparity"] += report.published.disparity;
  published_["depth"] += report.published.depth;
  published_["points2"] += report.published.points;
  published_["confidence"] += report.published.confidence;
  published_["disparity_image"] += report.published.disparity_image;
  last_ = report;
  have_frame_ = true;
  ++frames_since_output_status_;
  rate_status_.tick();
  stamp_status_.tick(report.stamp);
}

void DiagnosticsReporter::record_bad_input(const std::string& reason) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++bad_inputs_;
  last_bad_input_ = reason;
}

void DiagnosticsReporter::record_frame_without_subscriber() {
  std::lock_guard<std::mutex> lock(mutex_);
  ++without_subscriber_;
}

// The updater is not thread-safe: one thread at a time sets its hardware id and publishes.
void DiagnosticsReporter::publish_now() {
  std::lock_guard<std::mutex> publishing(publish_mutex_);
  std::string device;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    device = model_.device.empty() ? "none" : model_.device;
  }
  updater_.setHardwareID(device);
  updater_.force_update();  // calls fill(), which takes mutex_ itself
}

// diagnostic_updater's frequency and timestamp tasks merged into one status, as its TopicDiagnostic does.
// Without subscribers no frame is expected: the window restarts and the status says idle.
void DiagnosticsReporter::fill_output(diagnostic_updater::DiagnosticStatusWrapper& st) {
  bool active = false, fresh = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    active = failure_.empty() && inputs_subscribed_;
    fresh = frames_since_output_status_ > 0;
    frames_since_output_status_ = 0;
  }
  if (!active) {
    rate_status_.clear();
    st.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle: nothing subscribed or not running");
    return;
  }
  diagnostic_updater::DiagnosticStatusWrapper merged;
  merged.summary(diagnostic_msgs::DiagnosticStatus::OK, "");
  rate_status_.run(st);
  merged.mergeSummary(st);
  // A frame slower than the diagnostic period leaves some periods without one: that is the rate's business
  // (its 5-period window), not a timestamp fault, so the timestamps are judged only when frames came.
  if (fresh) {
    stamp_status_.run(st);
    merged.mergeSummary(st);
  }
  st.summary(merged);
}

double DiagnosticsReporter::rate_hz(const ros::WallTime& now) const {
  if (recent_frames_.size() < 2 || (now - recent_frames_.back()).toSec() > kRateWindowS) return 0.0;
  const double span = (recent_frames_.back() - recent_frames_.front()).toSec();
  return span > 0 ? (recent_frames_.size() - 1) / span : 0.0;
}

void DiagnosticsReporter::fill(diagnostic_updater::DiagnosticStatusWrapper& st) {
  std::lock_guard<std::mutex> lock(mutex_);
  const ros::WallTime now = ros::WallTime::now();
  if (!failure_.empty()) {
    st.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "not running: " + failure_);
  } else if (!inputs_subscribed_) {
    st.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle: no subscriber, inputs unsubscribed");
  } else if (rate_hz(now) <= 0.0) {
    st.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no frame processed in the last 5 s");
  } else {
    st.summary(diagnostic_msgs::DiagnosticStatus::OK, "running");
  }
  st.add("backend", model_.backend);
  st.add("matcher", model_.matcher_name);
  st.add("model", model_.model.empty() ? "(default)" : model_.model);
  if (!model_.config.empty()) st.add("config", model_.config);
  st.add("device", model_.device);
  st.add("precision", model_.precision);
  st.add("warm-up latency (ms)", fixed(model_.warmup_ms, 1));
  st.add("inputs subscribed", inputs_subscribed_ ? "true" : "false");
  st.add("rate (Hz)", fixed(rate_hz(now), 2));
  st.add("inference count", inferences_);
  st.add("dropped pairs", dropped_ ? dropped_() : 0);
  st.add("skipped bad input", bad_inputs_);
  if (!last_bad_input_.empty()) st.add("last bad input", last_bad_input_);
  st.add("skipped without subscriber", without_subscriber_);
  st.add("latency budget misses", budget_misses_);
  for (const auto& [output, count] : published_) st.add("published " + output, count);
  for (const auto& [stage, ms] : mean_ms_) st.add("latency " + stage + " (ms)", fixed(ms, 2));
  if (have_frame_) {
    st.add("input age at publish (ms)", fixed(last_.input_age_ms, 1));
    add_settings(st, last_);
  }
  for (const auto& [key, value] : static_settings_) st.add(key, value);
  std::string notes;
  for (const auto& n : reconfigure_notes_) notes += (notes.empty() ? "" : "; ") + n;
  st.add("reconfigure adjustments", notes.empty() ? "none" : notes);
}

}  // namespace ros1
}  // namespace mlg_stereo
