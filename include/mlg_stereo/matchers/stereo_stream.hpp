// The state of a camera stream between frames: each frame's refinement starts from the previous frame's
// result (a warm start) while the stream is continuous, and from the network's own estimate (cold) when it is
// not: the first frame, a stamp gap or a stamp going back, a new size, calibration or setting, a large
// photometric change, or a reset. One object for the node and the command line's sequence modes; ROS-free.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "mlg_stereo/matchers/scaled_matching.hpp"

namespace mlg_stereo {

// A live camera's matching scale for the mlg backend: what launch/stereo_depth.launch starts the network at
// (the other live defaults are the table's node column, common/frame_settings_table.hpp; a test compares the
// launch file with both), so that a 640x480 stream at 10 Hz gets disparity at a usable rate on two CPU cores
// (docs/performance.md, "A live camera"). SGBM keeps the input's scale. `mlg_stereo stream` plays sequences so.
namespace live_camera {
constexpr double kInputScale = 0.5;
}  // namespace live_camera

struct StreamOptions {
  bool warm_start = true;      // false: every frame cold (what a frame gets alone)
  double max_gap_s = 0.5;      // a longer gap between stamps starts cold
  // Mean |grey difference| (0..255) between the left views' 32x24 thumbnails above which the scene is taken
  // as changed (a cut, the lights, an exposure jump); camera motion at a stream's pace stays far below it.
  double max_photometric_change = 25.0;
  // Iterations stop when their mean update is below this (input px); 0 = never. The node's default.
  double convergence_px = node_match_settings().convergence_px;
};

// Why the last frame started cold ("" when it was warm).
struct StreamStep {
  ScaledMatch match;
  bool warm = false;
  std::string cold_reason;        // "first frame", "stamp gap 0.80 s", "size", "calibration", ...
  double photometric_change = 0;  // the thumbnail difference to the previous frame (0 for the first)
};

class StereoStream {
 public:
  explicit StereoStream(StreamOptions options = StreamOptions());

  // Matches one frame (match_input_range with options and scale as given, plus the warm start and
  // convergence). stamp_s: the frame's time in seconds; calibration: any text that changes when the
  // calibration does (it is only compared). Throws what the matcher throws; the stream then starts cold.
  StreamStep match(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right, double stamp_s,
                   const std::string& calibration, const MatchOptions& options, double scale);

  // The next frame starts cold, reported with this reason (a reconfigure, a jump the caller knows of).
  void reset(const std::string& reason);

  const StreamOptions& options() const { return options_; }
  void set_options(const StreamOptions& options);

 private:
  // "" when the frame continues the stream, else why not.
  std::string discontinuity(const cv::Mat& left, double stamp_s, const std::string& calibration,
                            const std::string& settings, double* change) const;

  StreamOptions options_;
  cv::Mat previous_disparity_;  // input size, input px, NaN unknown; empty: start cold
  cv::Mat previous_thumbnail_;  // CV_8UC1 32x24 of the previous left view
  double previous_stamp_ = 0;
  std::string previous_calibration_, previous_settings_;
  std::string pending_reset_ = "first frame";
};

// The 32x24 grey thumbnail the photometric check compares (any type match() accepts).
cv::Mat stream_thumbnail(const cv::Mat& image);

}  // namespace mlg_stereo
