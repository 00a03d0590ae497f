#include "mlg_stereo/ros/stereo_depth_node.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <map>

#include <dynamic_reconfigure/Config.h>
#include <ros/console.h>

#include "mlg_stereo/matchers/frame_pipeline.hpp"
#include "mlg_stereo/ros/message_conversion.hpp"

namespace mlg_stereo {
namespace ros1 {
namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The .cfg's values by the table's names (a unit test checks that the two name the same settings).
FrameSettings from_config(const StereoDepthConfig& c) {
  dynamic_reconfigure::Config message;
  c.__toMessage__(message);
  FrameSettings s;
  for (const auto& p : message.ints) set_setting(s, p.name, p.value);
  for (const auto& p : message.doubles) set_setting(s, p.name, p.value);
  for (const auto& p : message.bools) set_setting(s, p.name, p.value ? 1.0 : 0.0);
  return s;
}

void to_config(const FrameSettings& s, StereoDepthConfig* c) {
  dynamic_reconfigure::Config message;
  c->__toMessage__(message);
  for (auto& p : message.ints) p.value = static_cast<int>(setting_value(s, p.name));
  for (auto& p : message.doubles) p.value = setting_value(s, p.name);
  for (auto& p : message.bools) p.value = setting_value(s, p.name) != 0.0;
  c->__fromMessage__(message);
}

// A textured dummy pair: enough structure that every backend runs its full path once.
void make_warmup_pair(int width, int height, cv::Mat* left, cv::Mat* right) {
  cv::Mat noise(height, width + 16, CV_8UC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(255));
  *left = noise(cv::Rect(0, 0, width, height)).clone();
  *right = noise(cv::Rect(16, 0, width, height)).clone();
}

// DisparityImage convention: d = d_raw - (cx_l - cx_r). The matchers search d_raw from 0.
DisparityFields disparity_fields(const StereoCalibration& calib, const DepthProducts& products) {
  DisparityFields f;
  f.f = calib.fx;
  f.T = calib.baseline_m;
  f.min_disparity = 0.0 - calib.doffs();
  f.max_disparity = products.max_disparity_used - calib.doffs();
  f.delta_d = products.scale_back / 16.0;  // 1/16 matcher pixel (SGBM's fixed point; nominal for networks)
  return f;
}

}  // namespace

StereoDepthNode::StereoDepthNode(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh,
                                 const std::string& name)
    : nh_(nh), private_nh_(private_nh), name_(name) {}

StereoDepthNode::~StereoDepthNode() {
  // No new frames, then no frame in progress, then the objects that frames use.
  sync_timer_.stop();
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    if (inputs_) inputs_->unsubscribe();
  }
  if (worker_) {
    const std::uint64_t dropped = worker_->dropped();
    diagnostics_->set_dropped_source([dropped] { return dropped; });
    worker_->stop();
  }
  std::lock_guard<std::mutex> lock(connect_mutex_);
  inputs_.reset();  // only now: process() reads its topic names
  outputs_.reset();
}

bool StereoDepthNode::start() {
  diagnostics_ = std::make_unique<DiagnosticsReporter>(nh_, private_nh_, name_);
  const std::string param_error = read_static_params(private_nh_, &params_);
  if (!param_error.empty()) {
    ROS_ERROR("%s: %s", name_.c_str(), param_error.c_str());
    diagnostics_->set_failed(param_error);
    return false;
  }
  // Before the model: the server reads the initial values (~iterations, ...) that the warm-up uses.
  reconfigure_ = std::make_unique<ReconfigureServer>(reconfigure_mutex_, private_nh_);
  reconfigure_->set_callback([this](StereoDepthConfig& c, uint32_t level, const std::vector<std::string>& clamped) {
    on_reconfigure(c, level, clamped);
  });
  if (!load_matcher()) return false;

  worker_ = std::make_unique<InferenceWorker>([this](const StereoFrame& f) { process(f); });
  diagnostics_->set_dropped_source([this] { return worker_->dropped(); });
  std::map<std::string, std::string> static_settings{
      {"queue_size", std::to_string(params_.queue_size)},
      {"sync", params_.approximate_sync ? "approximate" : "exact"},
      {"image_transport", params_.image_transport},
      {"depth_encoding", params_.depth_encoding},
      {"depth_rep117", params_.depth_rep117 ? "true" : "false"}};
  const std::string runtime = matcher_->runtime_report();
  if (!runtime.empty()) static_settings["libtorch operators"] = runtime;
  diagnostics_->set_static_settings(static_settings);
  sync_monitor_ = std::make_unique<SyncMonitor>(InputSubscriber::monitor_order(resolve_input_topics(nh_)),
                                                params_.sync_warning_timeout);
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    inputs_ = std::make_unique<InputSubscriber>(nh_, private_nh_, params_,
                                                [this](StereoFrame f) { on_frame(std::move(f)); },
                                                sync_monitor_.get());
    outputs_ = std::make_unique<OutputPublishers>(nh_, [this] { update_input_subscription(); });
  }
  update_input_subscription();
  sync_timer_ = nh_.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { check_sync(); });
  return true;
}

bool StereoDepthNode::load_matcher() {
  const MatcherSpec& spec = params_.matcher;
  const std::string model = spec.model.empty() ? std::string("(default)") : spec.model;
  std::string error;
  if (!spec.model.empty() && !std::ifstream(spec.model, std::ios::binary).good()) {
    error = "model file '" + spec.model + "' does not exist or cannot be read";
  } else {
    try {
      matcher_ = create_matcher(spec);
    } catch (const std::exception& e) {
      error = "cannot load model '" + model + "' (backend " + spec.backend + "): " + e.what();
    }
  }
  double warmup_ms = 0.0;
  if (error.empty()) {
    try {
      warmup_ms = warm_up();
    } catch (const std::exception& e) {
      error = "warm-up of model '" + model + "' (backend " + spec.backend + ") failed: " + e.what();
    }
  }
  if (!error.empty()) {
    ROS_ERROR("%s: %s", name_.c_str(), error.c_str());
    diagnostics_->set_failed(error);
    matcher_.reset();
    return false;
  }
  diagnostics_->set_model(
      ModelInfo{spec.backend, spec.model, spec.config, spec.device, spec.precision, matcher_->name(), warmup_ms});
  ROS_INFO("%s: ready: backend %s (%s), device %s, model %s, warm-up %.1f ms", name_.c_str(), spec.backend.c_str(),
           matcher_->name().c_str(), spec.device.c_str(), model.c_str(), warmup_ms);
  if (!matcher_->runtime_all_right()) {  // checked by the warm-up's first network call, or here
    ROS_WARN("%s: on this CPU: %s", name_.c_str(), matcher_->runtime_report().c_str());
  }
  return true;
}

// Through the frame's own path at the live frames' settings (scale, stages) and the configured size, so that
// the first real frame finds the allocator pools and caches of its shapes.
double StereoDepthNode::warm_up() {
  const MatchOptions options(settings_snapshot().match());
  // Never below what the backend takes at the configured scale (the warm-up is not the user's frame).
  const double scale = options.input_scale > 0.0 ? options.input_scale : 1.0;
  const int floor = static_cast<int>(std::ceil(matcher_->minimum_side() / scale));
  cv::Mat left, right;
  make_warmup_pair(std::max(params_.warmup_width, floor), std::max(params_.warmup_height, floor), &left, &right);
  const auto start = Clock::now();
  match_frame(*matcher_, left, right, options);
  return ms_between(start, Clock::now());
}

void StereoDepthNode::on_reconfigure(StereoDepthConfig& config, uint32_t, const std::vector<std::string>& clamped) {
  std::vector<std::string> notes = clamped;
  const FrameSettings s = sanitize_settings(from_config(config), &notes, settings_snapshot());
  to_config(s, &config);  // the server publishes the adjusted values back to clients
  for (const auto& n : notes) ROS_WARN("%s: %s", name_.c_str(), n.c_str());
  {
    std::lock_guard<std::mutex> lock(settings_mutex_);
    settings_ = s;
  }
  if (diagnostics_) diagnostics_->set_reconfigure_notes(notes);
  stream_reset_ = true;
}

FrameSettings StereoDepthNode::settings_snapshot() const {
  std::lock_guard<std::mutex> lock(settings_mutex_);
  return settings_;
}

void StereoDepthNode::on_frame(StereoFrame frame) { worker_->submit(std::move(frame)); }

void StereoDepthNode::process(const StereoFrame& frame) {
  const auto start = Clock::now();
  OutputDemand demand = outputs_->demand();
  if (!demand.any()) {
    diagnostics_->record_frame_without_subscriber();
    return;
  }
  const FrameSettings settings = settings_snapshot();  // the only read of the settings for this frame
  const auto converting = Clock::now();
  const InputCheck check = check_stereo_inputs(*frame.left_image, *frame.left_info, *frame.right_image,
                                               *frame.right_info, inputs_->topics());
  if (!check.ok) {
    report_bad_input(check.topic, check.code, check.reason);
    return;
  }
  if (!check.warning.empty()) ROS_WARN_STREAM_ONCE(check.warning);
  cv::Mat left, right;
  try {
    left = image_to_mat(frame.left_image);
    right = image_to_mat(frame.right_image);
  } catch (const std::exception& e) {
    report_bad_input(inputs_->topics().left_image, "conversion", e.what());
    return;
  }
  demand.points = demand.points && take_points_slot(settings.points_max_rate);

  FrameReport report;
  report.settings = settings;
  report.stage_ms["queue"] = ms_between(frame.received, start);
  report.stage_ms["input_conversion"] = ms_between(converting, Clock::now());  // checks and cv_bridge
  DepthProducts products;
  try {
    if (stream_reset_.exchange(false)) stream_.reset("reconfigure");
    products = compute_depth_products(*matcher_, left, right, check.calibration, settings, demand,
                                      params_.depth_rep117, matching_budget_ms(settings, frame),
                                      stream_context(frame, check.calibration));
  } catch (const std::invalid_argument& e) {
    report_bad_input(inputs_->topics().left_image, "matcher_input", e.what());
    return;
  }
  const auto matched = Clock::now();
  publish_products(frame, check.calibration, products, demand, left, &report);
  const auto end = Clock::now();
  report.stage_ms["total"] = ms_between(start, end);
  // What follows matching (geometry is inside compute_depth_products; publication here), for the next budget.
  after_match_ms_ = ms_between(matched, end) + (products.stage_ms.count("geometry") ? products.stage_ms.at("geometry") : 0.0);
  report.latency_ms = ms_between(frame.received, end);
  report.over_budget = settings.max_latency_ms > 0.0 && report.latency_ms > settings.max_latency_ms;
  diagnostics_->record_frame(report);
}

StreamContext StereoDepthNode::stream_context(const StereoFrame& frame, const StereoCalibration& c) {
  StreamContext context;
  context.stream = &stream_;
  context.stamp_s = frame.left_image->header.stamp.toSec();
  std::ostringstream calibration;
  calibration.precision(17);
  calibration << c.fx << " " << c.fy << " " << c.cx_left << " " << c.cx_right << " " << c.cy << " " << c.baseline_m;
  context.calibration = calibration.str();
  return context;
}

// The matcher's share of the frame's budget: what is left after the time the pair waited and before what
// publication took last time. At least a sliver, so that one iteration still runs when the budget is spent.
double StereoDepthNode::matching_budget_ms(const FrameSettings& settings, const StereoFrame& frame) const {
  if (settings.max_latency_ms <= 0.0) return 0.0;
  const double left = settings.max_latency_ms - ms_between(frame.received, Clock::now()) - after_match_ms_;
  return std::max(left, 1e-3);
}

void StereoDepthNode::publish_products(const StereoFrame& frame, const StereoCalibration& calib,
                                       const DepthProducts& products, const OutputDemand& demand,
                                       const cv::Mat& left, FrameReport* report) {
  const auto start = Clock::now();
  // Every output: the input stamp and the left image's optical frame.
  std_msgs::Header header = frame.left_image->header;
  if (header.frame_id.empty()) header.frame_id = frame.left_info->header.frame_id;
  // Each output's message making and publishing, timed apart: the node's work around the matcher.
  const auto timed = [report](const char* name, const auto& publish) {
    const auto begin = Clock::now();
    publish();
    report->stage_ms[std::string("publish/") + name] = ms_between(begin, Clock::now());
  };
  if (demand.disparity) {
    timed("disparity", [&] {
      outputs_->publish_disparity(make_disparity_msg(header, products.disparity, disparity_fields(calib, products)));
    });
  }
  if (demand.depth) {
    timed("depth", [&] {
      outputs_->publish_depth(make_depth_msg(header, products.depth, params_.depth_encoding),
                              make_depth_info(header, *frame.left_info));
    });
  }
  if (demand.points) {
    const int decimation = report->settings.point_cloud_decimation;
    timed("points2", [&] { outputs_->publish_points(make_cloud_msg(header, products.points, to_bgr8(left), decimation)); });
  }
  if (demand.confidence) timed("confidence", [&] { outputs_->publish_confidence(make_float_msg(header, products.confidence)); });
  if (demand.disparity_image) {
    timed("disparity_image", [&] { outputs_->publish_disparity_image(make_float_msg(header, products.disparity)); });
  }

  report->published = demand;
  report->max_disparity_used = products.max_disparity_used;
  report->scale = products.scale;
  report->automatic_scale = products.automatic_scale;
  report->iterations_used = products.iterations_used;
  report->warm_start = products.warm_start;
  report->cold_reason = products.cold_reason;
  report->stage_ms.insert(products.stage_ms.begin(), products.stage_ms.end());
  report->stage_ms["publish"] = ms_between(start, Clock::now());
  report->input_age_ms = (ros::Time::now() - header.stamp).toSec() * 1000.0;
  report->stamp = header.stamp;
}

bool StereoDepthNode::take_points_slot(double max_rate) {
  if (max_rate <= 0.0) return true;
  const auto now = Clock::now();
  const double since_s = std::chrono::duration<double>(now - last_points_).count();
  if (last_points_ != Clock::time_point{} && since_s < 1.0 / max_rate) return false;
  last_points_ = now;
  return true;
}

void StereoDepthNode::report_bad_input(const std::string& topic, const std::string& code, const std::string& reason) {
  diagnostics_->record_bad_input(topic + ": " + reason);
  if (bad_input_log_.allow(code + topic, ros::WallTime::now())) {
    ROS_ERROR("%s: skipping frame: %s: %s", name_.c_str(), topic.c_str(), reason.c_str());
  }
}

void StereoDepthNode::update_input_subscription() {
  std::lock_guard<std::mutex> lock(connect_mutex_);
  if (!outputs_ || !inputs_) return;
  const bool wanted = outputs_->demand().any();
  if (wanted && !inputs_->subscribed()) {
    sync_monitor_->reset(ros::WallTime::now());
    inputs_->subscribe();
    ROS_DEBUG("%s: an output has a subscriber: subscribing to the inputs", name_.c_str());
  } else if (!wanted && inputs_->subscribed()) {
    inputs_->unsubscribe();
    ROS_DEBUG("%s: no output has a subscriber: unsubscribing from the inputs", name_.c_str());
  }
  diagnostics_->set_inputs_subscribed(inputs_->subscribed());
}

void StereoDepthNode::check_sync() {
  {
    std::lock_guard<std::mutex> lock(connect_mutex_);
    if (!inputs_ || !inputs_->subscribed()) return;
  }
  const auto report = sync_monitor_->check(ros::WallTime::now());
  if (!report) return;
  ROS_ERROR("%s: %s", name_.c_str(), report->text.c_str());
}

}  // namespace ros1
}  // namespace mlg_stereo
