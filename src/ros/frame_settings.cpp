#include "mlg_stereo/ros/frame_settings.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace mlg_stereo {
namespace stereo_node {
namespace {

constexpr int kMinDisparity = 16;
constexpr int kMaxDisparity = 3072;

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
  s.iterations = clamp_noted("iterations", s.iterations, 1, 64, notes);
  s.max_disparity = clamp_noted("max_disparity", s.max_disparity, kMinDisparity, kMaxDisparity, notes);
  // 0 asks for the automatic scale; anything else that is not a usable factor is brought into range.
  if (std::isnan(s.input_scale) || s.input_scale < 0.0) s.input_scale = 0.1;
  if (s.input_scale != 0.0) s.input_scale = clamp_noted("input_scale", s.input_scale, 0.1, 1.0, notes);
  s.min_depth = clamp_noted("min_depth", s.min_depth, 0.0, 1e4, notes);
  s.max_depth = clamp_noted("max_depth", s.max_depth, 0.01, 1e4, notes);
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
  s.point_cloud_decimation = clamp_noted("point_cloud_decimation", s.point_cloud_decimation, 1, 16, notes);
  s.points_max_rate = clamp_noted("points_max_rate", s.points_max_rate, 0.0, 100.0, notes);
  s.max_latency_ms = clamp_noted("max_latency_ms", s.max_latency_ms, 0.0, 60000.0, notes);
  return s;
}

}  // namespace stereo_node
}  // namespace mlg_stereo
