// OpenCV semi-global block matching, with two presets: the defaults of ROS 1 stereo_image_proc, so that users
// switching from stereo_image_proc get the disparity they know, and the settings OpenCV recommends (its
// stereo_match sample and the StereoSGBM documentation), a much stronger baseline.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "mlg_stereo/matchers/stereo_matcher.hpp"

namespace mlg_stereo {

// Preset "stereo_image_proc" (the default): ros-perception/image_pipeline, stereo_image_proc/cfg/Disparity.cfg
// (noetic) and the ROS 2 disparity_node.cpp parameter table, which agree:
//   prefilter_cap 31, correlation_window_size 15, min_disparity 0, disparity_range 64 (here replaced by
//   MatchOptions::max_disparity rounded up to a multiple of 16), uniqueness_ratio 15, speckle_size 100,
//   speckle_range 4, P1 200, P2 400 (fixed values there, not OpenCV's 8*cn*w^2 / 32*cn*w^2 suggestion),
//   disp12MaxDiff 0, fullDP false (cv::StereoSGBM::MODE_SGBM).
// texture_threshold (10) and prefilter_size (9) exist for StereoBM only; cv::StereoSGBM has no such setting.
// Preset "opencv": block 5, P1 = 8 * block^2, P2 = 32 * block^2 (one channel), MODE_SGBM_3WAY, uniqueness 10,
// speckle window 100 and range 2, disp12MaxDiff 1, prefilter_cap 63 (OpenCV's samples/cpp/stereo_match.cpp).
// Images are matched in 8-bit grey, as stereo_image_proc converts its inputs to mono8.
struct SgbmParameters {
  int prefilter_cap = 31;
  int block_size = 15;  // correlation_window_size
  int min_disparity = 0;
  int uniqueness_ratio = 15;
  int speckle_window_size = 100;  // speckle_size
  int speckle_range = 4;
  int p1 = 200;
  int p2 = 400;
  int disp12_max_diff = 0;
  bool full_dp = false;
  bool three_way = false;  // cv::StereoSGBM::MODE_SGBM_3WAY (full_dp wins when both are set)
};

constexpr const char* kDefaultSgbmPreset = "stereo_image_proc";
// "stereo_image_proc", "opencv": the names sgbm_preset takes, in the order help texts list them.
const std::vector<std::string>& sgbm_preset_names();
std::string sgbm_preset_names_text();  // "stereo_image_proc | opencv"
// The preset's parameters; std::invalid_argument naming the value and the presets for an unknown name.
SgbmParameters sgbm_preset(const std::string& name);

// Ignores spec.model/config/precision; the device must be "cpu"; spec.sgbm_preset names the parameters.
// Output disparity is d_raw in pixels (float, 1/16 px steps), NaN where SGBM has no estimate (including the
// leftmost min_disparity + range columns). max_disparity_used = the number of disparities searched (>= 16,
// a multiple of 16).
// std::runtime_error naming the device or preset at fault.
std::unique_ptr<StereoMatcher> create_sgbm_matcher(const MatcherSpec& spec);

}  // namespace mlg_stereo
