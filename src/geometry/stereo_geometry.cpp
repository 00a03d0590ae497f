#include "mlg_stereo/geometry/stereo_geometry.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace mlg_stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

void require_finite(double value, const char* field) {
  if (!std::isfinite(value)) {
    throw std::invalid_argument(std::string("stereo calibration: ") + field + " is not finite");
  }
}

void check_inputs(const cv::Mat& disparity, const StereoCalibration& calib, const DepthLimits& limits) {
  if (disparity.type() != CV_32FC1) {
    throw std::invalid_argument("disparity_to_depth: disparity must be CV_32FC1");
  }
  calib.validate();
  if (!(limits.min_depth_m >= 0.0) || !(limits.max_depth_m > limits.min_depth_m)) {
    throw std::invalid_argument("depth limits: need 0 <= min_depth_m < max_depth_m");
  }
}

// Depth of pixel column x with raw disparity d, or NaN when the pixel has no valid depth.
inline float depth_at(int x, float d, double fx_b, double doffs, const DepthLimits& limits) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  if (!std::isfinite(d) || x - d < 0.0f) return kNaN;  // right-image match outside the image
  const double denom = d - doffs;
  if (denom <= 0.0) return limits.rep117 ? kInf : kNaN;  // at or beyond infinity
  const double z = fx_b / denom;
  if (z < limits.min_depth_m) return limits.rep117 ? -kInf : kNaN;
  if (z > limits.max_depth_m) return limits.rep117 ? kInf : kNaN;
  return static_cast<float>(z);
}

}  // namespace

void StereoCalibration::validate() const {
  require_finite(fx, "fx");
  require_finite(fy, "fy");
  require_finite(cx_left, "cx_left");
  require_finite(cx_right, "cx_right");
  require_finite(cy, "cy");
  require_finite(baseline_m, "baseline_m");
  if (fx <= 0) throw std::invalid_argument("stereo calibration: fx must be > 0, got " + std::to_string(fx));
  if (fy < 0) throw std::invalid_argument("stereo calibration: fy must be >= 0 (0 = fx), got " + std::to_string(fy));
  if (baseline_m <= 0) {
    throw std::invalid_argument("stereo calibration: baseline_m must be > 0, got " + std::to_string(baseline_m));
  }
}

StereoCalibration StereoCalibration::scaled(double scale) const {
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw std::invalid_argument("StereoCalibration::scaled: scale must be finite and > 0");
  }
  StereoCalibration out = *this;
  out.fx *= scale;
  out.fy *= scale;
  out.cx_left *= scale;
  out.cx_right *= scale;
  out.cy *= scale;
  return out;  // the baseline is a physical length and does not change
}

cv::Mat disparity_to_depth(const cv::Mat& disparity, const StereoCalibration& calib, const DepthLimits& limits) {
  check_inputs(disparity, calib, limits);
  const double fx_b = calib.fx * calib.baseline_m;
  const double doffs = calib.doffs();
  cv::Mat depth(disparity.size(), CV_32FC1);
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    float* z = depth.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x) z[x] = depth_at(x, d[x], fx_b, doffs, limits);
  }
  return depth;
}

cv::Mat disparity_to_points(const cv::Mat& disparity, const StereoCalibration& calib, const DepthLimits& limits) {
  DepthLimits nan_only = limits;  // a point has coordinates or none: NaN, never an infinite point
  nan_only.rep117 = false;
  const cv::Mat depth = disparity_to_depth(disparity, calib, nan_only);
  const double fy = calib.fy > 0 ? calib.fy : calib.fx;
  cv::Mat points(disparity.size(), CV_32FC3);
  for (int y = 0; y < depth.rows; ++y) {
    const float* z = depth.ptr<float>(y);
    cv::Vec3f* p = points.ptr<cv::Vec3f>(y);
    const double ny = (y - calib.cy) / fy;
    for (int x = 0; x < depth.cols; ++x) {
      if (std::isnan(z[x])) {
        p[x] = cv::Vec3f(kNaN, kNaN, kNaN);
        continue;
      }
      const double nx = (x - calib.cx_left) / calib.fx;
      p[x] = cv::Vec3f(static_cast<float>(nx * z[x]), static_cast<float>(ny * z[x]), z[x]);
    }
  }
  return points;
}

}  // namespace mlg_stereo
