// Disparity to depth and 3-D points for a rectified pair. The principal-point offset between the two
// rectified cameras (cx_left != cx_right on verged or cropped rigs) is applied here and nowhere else.
#pragma once

#include <opencv2/core.hpp>

namespace mlg_stereo {

struct StereoCalibration {
  double fx = 0;          // rectified focal length in pixels (left camera)
  double fy = 0;          // 0 = same as fx
  double cx_left = 0;     // principal points of the rectified cameras, pixels
  double cx_right = 0;
  double cy = 0;
  double baseline_m = 0;  // > 0, metres

  // d_raw = x_left - x_right; the disparity of a point at infinity is cx_left - cx_right.
  double doffs() const { return cx_left - cx_right; }
  // Throws std::invalid_argument naming the field when fx <= 0, baseline <= 0 or a value is not finite.
  void validate() const;
  // For an input resized by `scale` (network resolution): focal lengths and principal points scale.
  StereoCalibration scaled(double scale) const;
};

struct DepthLimits {
  double min_depth_m = 0.0;   // depth below this -> invalid
  double max_depth_m = 1e9;   // depth above this -> invalid
  // REP 117 values instead of NaN for the two informative cases: +Inf beyond max_depth or at zero disparity
  // (nothing within range: free space), -Inf below min_depth (too close). No match stays NaN.
  bool rep117 = false;
};

// disparity: CV_32FC1 raw disparity d_raw = x_l - x_r (NaN = invalid). Returns CV_32FC1 depth Z in metres
// along the optical axis, Z = fx * B / (d_raw - doffs); NaN where d_raw - doffs <= 0, where x - d_raw < 0
// (the matching pixel lies outside the right image) or outside the limits (with limits.rep117: +Inf where
// d_raw - doffs <= 0 or Z > max_depth_m, -Inf where Z < min_depth_m).
cv::Mat disparity_to_depth(const cv::Mat& disparity, const StereoCalibration& calib, const DepthLimits& limits = {});

// Organised point cloud: CV_32FC3 (X, Y, Z) in metres in the left optical frame; NaN where depth is invalid.
cv::Mat disparity_to_points(const cv::Mat& disparity, const StereoCalibration& calib, const DepthLimits& limits = {});

}  // namespace mlg_stereo
