// One frame from images to disparity, depth, points and confidence, at input resolution. ROS-free: the
// matching is the frame pipeline's (matchers/frame_pipeline.hpp match_frame), the geometry the core's
// (disparity_to_depth/points); this only masks.
#pragma once

#include <map>
#include <string>

#include <opencv2/core.hpp>

#include "mlg_stereo/geometry/stereo_geometry.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/matchers/frame_pipeline.hpp"
#include "mlg_stereo/ros/frame_settings.hpp"

namespace mlg_stereo {
namespace ros1 {

// Which outputs have subscribers; outputs nobody listens to are not computed.
struct OutputDemand {
  bool disparity = false;
  bool depth = false;
  bool points = false;
  bool confidence = false;
  bool disparity_image = false;  // the disparity as a plain 32FC1 image, for viewers without DisparityImage
  bool any() const { return disparity || depth || points || confidence || disparity_image; }
};

struct DepthProducts {
  // CV_32FC1 in the DisparityImage convention d = x_l - x_r - (cx_l - cx_r), NaN = invalid. A pixel is valid
  // exactly where `depth` is, so disparity, depth and points agree pixel for pixel.
  cv::Mat disparity;
  cv::Mat depth;       // CV_32FC1 metres along optical Z; NaN no match, and with REP 117 +Inf far, -Inf near
  cv::Mat points;      // CV_32FC3 metres, left optical frame (only when demanded)
  cv::Mat confidence;  // CV_32FC1 in [0, 1]; 1/0 validity when the backend has no confidence
  double scale_back = 1.0;           // W_in / W_net, applied to the matcher's disparity
  double max_disparity_used = 0.0;   // upper end of the searched raw range, input pixels
  double scale = 1.0;                // the matching scale that ran
  bool automatic_scale = false;      // chosen to fit the model's trained range (input_scale 0)
  int iterations_used = 0;
  bool warm_start = false;   // started from the previous frame's result
  std::string cold_reason;   // why not, when it did not
  std::map<std::string, double> stage_ms;
};

// left, right: matcher inputs of the same size and type. calib: at input resolution (outputs are at input
// resolution, so the published camera_info is the input's). Throws what the matcher throws.
DepthProducts compute_depth_products(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                                     const StereoCalibration& calib, const FrameSettings& settings,
                                     const OutputDemand& demand, bool rep117_depth = true,
                                     double match_budget_ms = 0.0, const StreamContext& stream = StreamContext());

}  // namespace ros1
}  // namespace mlg_stereo
