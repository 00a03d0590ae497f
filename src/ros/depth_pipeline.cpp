#include "mlg_stereo/ros/depth_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace mlg_stereo {
namespace stereo_node {
namespace {

using Clock = std::chrono::steady_clock;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

cv::Mat resized(const cv::Mat& image, const cv::Size& size, int interpolation) {
  if (image.size() == size) return image;
  cv::Mat out;
  cv::resize(image, out, size, 0, 0, interpolation);
  return out;
}

// Nearest neighbour: keeps NaN holes as they are and never blends foreground with background across a depth
// edge (linear interpolation would create flying pixels there).
cv::Mat disparity_at_input(const cv::Mat& disparity, const cv::Size& input, double scale_back) {
  cv::Mat out = resized(disparity, input, cv::INTER_NEAREST).clone();
  if (scale_back != 1.0) out *= scale_back;  // NaN stays NaN
  return out;
}

cv::Mat confidence_at_input(const cv::Mat& confidence, const cv::Size& input) {
  cv::Mat out = resized(confidence, input, cv::INTER_NEAREST).clone();
  cv::patchNaNs(out, 0.0);
  cv::min(cv::max(out, 0.0), 1.0, out);
  return out;
}

// `m != m` does not flag NaN in OpenCV's compare; `m == m` is false exactly at NaN.
cv::Mat nan_mask(const cv::Mat& m) { return ~(m == m); }

cv::Mat validity_as_confidence(const cv::Mat& disparity) {
  cv::Mat valid = disparity == disparity;  // false exactly at NaN
  cv::Mat out;
  valid.convertTo(out, CV_32FC1, 1.0 / 255.0);
  return out;
}

}  // namespace

cv::Size network_size(const cv::Size& input, double input_scale) {
  const double s = std::min(std::max(input_scale, 1e-3), 1.0);
  return {std::max(1, static_cast<int>(std::lround(input.width * s))),
          std::max(1, static_cast<int>(std::lround(input.height * s)))};
}

DepthProducts compute_depth_products(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                                     const StereoCalibration& calib, const FrameSettings& settings,
                                     const OutputDemand& demand) {
  DepthProducts out;
  auto start = Clock::now();
  const cv::Size net = network_size(left.size(), settings.input_scale);
  const cv::Mat left_net = resized(left, net, cv::INTER_AREA);
  const cv::Mat right_net = resized(right, net, cv::INTER_AREA);
  out.stage_ms["resize"] = ms_since(start);

  start = Clock::now();
  MatchOptions options;
  options.iterations = settings.iterations;
  options.max_disparity = settings.max_disparity;
  MatchResult match = matcher.match(left_net, right_net, options);
  out.stage_ms["match"] = ms_since(start);
  for (const auto& [stage, ms] : match.stage_ms) out.stage_ms["match/" + stage] = ms;

  start = Clock::now();
  // Disparity is measured in matcher pixels; W_in / W_net converts it to input pixels.
  out.scale_back = static_cast<double>(left.cols) / net.width;
  out.max_disparity_used = match.max_disparity_used * out.scale_back;
  out.iterations_used = match.iterations_used;
  cv::Mat raw = disparity_at_input(match.disparity, left.size(), out.scale_back);  // d_raw = x_l - x_r
  if (!match.confidence.empty()) out.confidence = confidence_at_input(match.confidence, left.size());
  if (settings.confidence_threshold > 0.0 && !out.confidence.empty()) {
    raw.setTo(cv::Scalar(kNaN), out.confidence < settings.confidence_threshold);
  }

  // The core applies cx_l - cx_r, the visibility check and the limits; the disparity image takes its validity
  // from the depth so that the three outputs agree.
  DepthLimits limits;
  limits.min_depth_m = settings.min_depth;
  limits.max_depth_m = settings.max_depth;
  out.depth = disparity_to_depth(raw, calib, limits);
  if (demand.points) out.points = disparity_to_points(raw, calib, limits);
  if (demand.disparity || demand.disparity_image) {
    out.disparity = raw - calib.doffs();
    out.disparity.setTo(cv::Scalar(kNaN), nan_mask(out.depth));
  }
  if (out.confidence.empty()) out.confidence = validity_as_confidence(out.depth);
  out.stage_ms["geometry"] = ms_since(start);
  return out;
}

}  // namespace stereo_node
}  // namespace mlg_stereo
