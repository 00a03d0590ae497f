#include "mlg_stereo/ros/depth_pipeline.hpp"

#include <chrono>
#include <limits>

#include "mlg_stereo/matchers/frame_pipeline.hpp"

namespace mlg_stereo {
namespace ros1 {
namespace {

using Clock = std::chrono::steady_clock;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// `m != m` does not flag NaN in OpenCV's compare; `m == m` is false exactly at NaN.
cv::Mat nan_mask(const cv::Mat& m) { return ~(m == m); }
// NaN and +-Inf: the pixels without a depth value (REP 117's infinities are not measurements).
cv::Mat non_finite_mask(const cv::Mat& m) { return nan_mask(m) | (cv::abs(m) == std::numeric_limits<float>::infinity()); }

cv::Mat validity_as_confidence(const cv::Mat& disparity) {
  cv::Mat valid = ~non_finite_mask(disparity);
  cv::Mat out;
  valid.convertTo(out, CV_32FC1, 1.0 / 255.0);
  return out;
}

}  // namespace

DepthProducts compute_depth_products(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                                     const StereoCalibration& calib, const FrameSettings& settings,
                                     const OutputDemand& demand, bool rep117_depth, double match_budget_ms,
                                     const StreamContext& stream) {
  DepthProducts out;
  MatchOptions options(settings.match());
  options.time_budget_ms = match_budget_ms;
  StreamStep step = match_frame(matcher, left, right, options, stream);
  if (stream.stream) {
    out.warm_start = step.warm;
    out.cold_reason = step.cold_reason;
  }
  ScaledMatch match = std::move(step.match);
  out.scale = match.scale;
  out.automatic_scale = match.automatic;
  out.stage_ms = match.result.stage_ms;
  out.scale_back = match.scale_back;
  out.max_disparity_used = match.max_disparity_used;
  out.iterations_used = match.result.iterations_used;
  cv::Mat raw = match.result.disparity;  // d_raw = x_l - x_r, input pixels
  out.confidence = match.result.confidence;

  auto start = Clock::now();
  if (settings.confidence_threshold > 0.0 && !out.confidence.empty()) {
    raw.setTo(cv::Scalar(kNaN), out.confidence < settings.confidence_threshold);
  }

  // The core applies cx_l - cx_r, the visibility check and the limits; the disparity image takes its validity
  // from the depth so that the three outputs agree.
  DepthLimits limits;
  limits.min_depth_m = settings.min_depth;
  limits.max_depth_m = settings.max_depth;
  limits.rep117 = rep117_depth;
  out.depth = disparity_to_depth(raw, calib, limits);
  if (demand.points) out.points = disparity_to_points(raw, calib, limits);
  if (demand.disparity || demand.disparity_image) {
    out.disparity = raw - calib.doffs();
    out.disparity.setTo(cv::Scalar(kNaN), non_finite_mask(out.depth));
  }
  if (out.confidence.empty()) out.confidence = validity_as_confidence(out.depth);
  out.stage_ms["geometry"] = ms_since(start);
  return out;
}

}  // namespace ros1
}  // namespace mlg_stereo
