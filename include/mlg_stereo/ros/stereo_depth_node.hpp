// The stereo depth node, shared by the nodelet (mlg_stereo/stereo_depth) and the standalone executable
// (stereo_depth_node): wiring of inputs, worker, matcher, outputs, dynamic reconfigure and diagnostics.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <boost/thread/recursive_mutex.hpp>
#include <ros/node_handle.h>

#include "mlg_stereo/StereoDepthConfig.h"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/ros/camera_validation.hpp"
#include "mlg_stereo/ros/depth_pipeline.hpp"
#include "mlg_stereo/ros/diagnostics_reporter.hpp"
#include "mlg_stereo/ros/frame_settings.hpp"
#include "mlg_stereo/ros/inference_worker.hpp"
#include "mlg_stereo/ros/input_subscriber.hpp"
#include "mlg_stereo/ros/keyed_throttle.hpp"
#include "mlg_stereo/ros/node_params.hpp"
#include "mlg_stereo/ros/output_publishers.hpp"
#include "mlg_stereo/ros/reconfigure_server.hpp"
#include "mlg_stereo/ros/sync_monitor.hpp"

namespace mlg_stereo {
namespace ros1 {

class StereoDepthNode {
 public:
  // nh: topics; private_nh: parameters and dynamic reconfigure; name: for diagnostics.
  StereoDepthNode(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh, const std::string& name);
  ~StereoDepthNode();
  StereoDepthNode(const StereoDepthNode&) = delete;
  StereoDepthNode& operator=(const StereoDepthNode&) = delete;

  // Reads parameters, loads and warms up the model, then starts serving. On failure logs a fatal error
  // (naming the model file) and returns false; the node then publishes nothing but diagnostics.
  bool start();

 private:
  bool load_matcher();
  double warm_up();
  void on_reconfigure(StereoDepthConfig& config, uint32_t level, const std::vector<std::string>& clamped);
  FrameSettings settings_snapshot() const;
  void on_frame(StereoFrame frame);
  void process(const StereoFrame& frame);
  void publish_products(const StereoFrame& frame, const StereoCalibration& calib, const DepthProducts& products,
                        const OutputDemand& demand, const cv::Mat& left, FrameReport* report);
  bool take_points_slot(double max_rate);
  double matching_budget_ms(const FrameSettings& settings, const StereoFrame& frame) const;
  // The stream this frame continues (stamp, calibration) for the warm start.
  StreamContext stream_context(const StereoFrame& frame, const StereoCalibration& calibration);
  void report_bad_input(const std::string& topic, const std::string& code, const std::string& reason);
  void update_input_subscription();
  void check_sync();

  ros::NodeHandle nh_;
  ros::NodeHandle private_nh_;
  std::string name_;
  StaticParams params_;
  std::unique_ptr<DiagnosticsReporter> diagnostics_;
  std::unique_ptr<StereoMatcher> matcher_;

  mutable std::mutex settings_mutex_;
  FrameSettings settings_;
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<ReconfigureServer> reconfigure_;

  std::unique_ptr<SyncMonitor> sync_monitor_;
  KeyedThrottle bad_input_log_{5.0};
  std::chrono::steady_clock::time_point last_points_{};
  double after_match_ms_ = 0.0;  // geometry and publication of the last frame (worker thread only)
  StereoStream stream_;           // the previous frame's result for the warm start (worker thread only)
  std::atomic<bool> stream_reset_{false};  // a reconfigure asks the worker to start the next frame cold
  std::mutex connect_mutex_;
  std::unique_ptr<OutputPublishers> outputs_;
  std::unique_ptr<InputSubscriber> inputs_;
  std::unique_ptr<InferenceWorker> worker_;
  ros::WallTimer sync_timer_;
};

}  // namespace ros1
}  // namespace mlg_stereo
