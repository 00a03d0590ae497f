#include "mlg_stereo/ros/frame_settings.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "mlg_stereo/common/setting_ranges.hpp"

namespace mlg_stereo {
namespace ros1 {
namespace {

using namespace ranges;

template <typename T>
T clamp_noted(const char* name, T value, T lo, T hi, std::vector<std::string>* notes) {
  const T clamped = std::min(std::max(value, lo), hi);
  if (clamped != value && notes) {
    std::ostringstream text;
    text << name << " " << value << " is outside [" << lo << ", " << hi << "]; using " << clamped;
    notes->push_back(text.str());
  }
  return clamped;
}

}  // namespace

FrameSettings sanitize_settings(const FrameSettings& requested, std::vector<std::string>* notes,
                                const FrameSettings& previous) {
  FrameSettings s = requested;
  s.iterations = clamp_noted("iterations", s.iterations, kMinIterations, kMaxIterations, notes);
  s.refinement_radius = clamp_noted("refinement_radius", s.refinement_radius, 0, kMaxRefinementRadius, notes);
  s.max_disparity = clamp_noted("max_disparity", s.max_disparity, kMinDisparityRange, kMaxDisparityRange, notes);
  // 0 asks for the automatic scale; anything else that is not a usable factor is brought into range.
  if (std::isnan(s.input_scale) || s.input_scale < 0.0) s.input_scale = kMinScale;
  if (s.input_scale != 0.0) s.input_scale = clamp_noted("input_scale", s.input_scale, kMinScale, kMaxScale, notes);
  s.min_depth = clamp_noted("min_depth", s.min_depth, 0.0, kMaxMinDepth, notes);
  s.max_depth = clamp_noted("max_depth", s.max_depth, kMinMaxDepth, kMaxMaxDepth, notes);
  if (s.min_depth >= s.max_depth) {
    if (notes) {
      std::ostringstream text;
      text << "min_depth " << s.min_depth << " must be below max_depth " << s.max_depth << "; refused, keeping "
           << previous.min_depth << " .. " << previous.max_depth << " m";
      notes->push_back(text.str());
    }
    s.min_depth = previous.min_depth;
    s.max_depth = previous.max_depth;
  }
  s.confidence_threshold = clamp_noted("confidence_threshold", s.confidence_threshold, 0.0, 1.0, notes);
  s.point_cloud_decimation = clamp_noted("point_cloud_decimation", s.point_cloud_decimation, 1, kMaxPointCloudDecimation, notes);
  s.points_max_rate = clamp_noted("points_max_rate", s.points_max_rate, 0.0, kMaxPointsRate, notes);
  s.max_latency_ms = clamp_noted("max_latency_ms", s.max_latency_ms, 0.0, kMaxLatencyMs, notes);
  if (std::isnan(s.convergence_px)) s.convergence_px = 0.0;
  s.convergence_px = clamp_noted("convergence_px", s.convergence_px, 0.0, kMaxConvergencePx, notes);
  return s;
}

}  // namespace ros1
}  // namespace mlg_stereo
