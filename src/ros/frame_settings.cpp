#include "mlg_stereo/ros/frame_settings.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace mlg_stereo {
namespace stereo_node {
namespace {

constexpr int kDisparityStep = 32;  // learned matchers build cost volumes at 1/4..1/32 resolution
constexpr int kMinDisparity = 32;
constexpr int kMaxDisparity = 768;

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

int snap_max_disparity(int requested) {
  const int rounded = static_cast<int>(std::lround(static_cast<double>(requested) / kDisparityStep)) * kDisparityStep;
  return std::min(std::max(rounded, kMinDisparity), kMaxDisparity);
}

FrameSettings sanitize_settings(const FrameSettings& requested, std::vector<std::string>* notes) {
  FrameSettings s = requested;
  s.iterations = clamp_noted("iterations", s.iterations, 1, 64, notes);
  s.max_disparity = snap_max_disparity(requested.max_disparity);
  if (s.max_disparity != requested.max_disparity && notes) {
    notes->push_back("max_disparity " + std::to_string(requested.max_disparity) +
                     " is not a multiple of 32 in [32, 768]; using " + std::to_string(s.max_disparity));
  }
  if (!(s.input_scale > 0.0)) s.input_scale = 0.1;  // also catches NaN
  s.input_scale = clamp_noted("input_scale", s.input_scale, 0.1, 1.0, notes);
  s.min_depth = clamp_noted("min_depth", s.min_depth, 0.0, 1e4, notes);
  s.max_depth = clamp_noted("max_depth", s.max_depth, 0.01, 1e4, notes);
  if (s.min_depth > s.max_depth) {
    if (notes) notes->push_back("min_depth exceeds max_depth; using max_depth for both");
    s.min_depth = s.max_depth;
  }
  s.confidence_threshold = clamp_noted("confidence_threshold", s.confidence_threshold, 0.0, 1.0, notes);
  s.point_cloud_decimation = clamp_noted("point_cloud_decimation", s.point_cloud_decimation, 1, 16, notes);
  s.points_max_rate = clamp_noted("points_max_rate", s.points_max_rate, 0.0, 100.0, notes);
  return s;
}

}  // namespace stereo_node
}  // namespace mlg_stereo
