#include "mlg_stereo/matchers/scaled_matching.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/matchers/disparity_stages.hpp"

namespace mlg_stereo {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// After the stages: in [0, 1], no NaN.
cv::Mat clamped_confidence(const cv::Mat& confidence) {
  cv::Mat out = confidence.clone();
  cv::patchNaNs(out, 0.0);
  cv::min(cv::max(out, 0.0), 1.0, out);
  return out;
}

}  // namespace

cv::Size matching_size(const cv::Size& input, double scale) {
  const double s = std::min(std::max(scale, 1e-3), 1.0);
  return {std::max(1, static_cast<int>(std::lround(input.width * s))),
          std::max(1, static_cast<int>(std::lround(input.height * s)))};
}

double automatic_scale(int max_disparity, int trained_max_disparity) {
  if (trained_max_disparity <= 0 || max_disparity <= trained_max_disparity) return 1.0;
  return static_cast<double>(trained_max_disparity) / max_disparity;
}

ScaledMatch match_input_range(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                              const MatchOptions& options, double scale) {
  const bool automatic = scale == kAutomaticScale;
  if (automatic) {
    scale = automatic_scale(options.max_disparity, matcher.trained_max_disparity());
    // Never below what the backend accepts: a small image is matched as small as allowed, not refused.
    const double floor = static_cast<double>(matcher.minimum_side()) / std::min(left.cols, left.rows);
    scale = std::min(1.0, std::max(scale, floor));
  }
  const cv::Size size = matching_size(left.size(), scale);
  MatchOptions matched = options;
  matched.max_disparity = std::max(
      1, static_cast<int>(std::ceil(options.max_disparity * static_cast<double>(size.width) / left.cols - 1e-9)));
  ScaledMatch out = match_at_scale(matcher, left, right, matched, scale);
  out.scale = scale;
  out.automatic = automatic;
  return out;
}

ScaledMatch match_at_scale(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                           const MatchOptions& options, double scale) {
  ScaledMatch out;
  auto start = Clock::now();
  const cv::Size size = matching_size(left.size(), scale);
  const cv::Mat left_small = resized(left, size, cv::INTER_AREA);
  const cv::Mat right_small = resized(right, size, cv::INTER_AREA);
  const double to_matched = static_cast<double>(size.width) / left.cols;
  MatchOptions matched = options;
  if (!options.initial_disparity.empty()) {
    matched.initial_disparity = resized(options.initial_disparity, size, cv::INTER_NEAREST).clone();
    if (to_matched != 1.0) matched.initial_disparity *= to_matched;  // NaN stays NaN
  }
  matched.convergence_px = options.convergence_px * to_matched;
  const double resize_ms = ms_since(start);

  start = Clock::now();
  MatchResult match = matcher.match(left_small, right_small, matched);
  const double match_ms = ms_since(start);

  start = Clock::now();
  StageFrame frame;
  frame.grey_left = to_grey8(left_small);
  frame.grey_right = to_grey8(right_small);
  frame.disparity = match.disparity;
  frame.confidence = match.confidence;
  frame.max_disparity = matched.max_disparity;
  frame.input_left = left;
  frame.input_right = right;
  out.result.stage_ms["resize"] = resize_ms + ms_since(start);
  out.result.stage_ms["match"] = match_ms;
  for (const auto& [stage, ms] : match.stage_ms) out.result.stage_ms["match/" + stage] = ms;
  run_stages(matcher.stages(), frame, matched, &out.result.stage_ms);

  out.scale_back = static_cast<double>(left.cols) / size.width;
  out.max_disparity_used = match.max_disparity_used * out.scale_back;
  out.result.disparity = frame.disparity;
  if (!frame.confidence.empty()) out.result.confidence = clamped_confidence(frame.confidence);
  out.result.max_disparity_used = static_cast<int>(std::lround(out.max_disparity_used));
  out.scale = std::min(std::max(scale, 1e-3), 1.0);
  out.result.iterations_used = match.iterations_used;
  out.result.warm_started = match.warm_started;
  out.result.last_update_px = match.last_update_px < 0 ? match.last_update_px : match.last_update_px * out.scale_back;
  return out;
}

}  // namespace mlg_stereo
