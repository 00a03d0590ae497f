// Per-pixel choice between the network's dense estimate and SGBM's sparse one: where SGBM answers and the
// two disagree, the disparity whose census matching cost, averaged over a small window of the disparity
// field around the pixel, is clearly lower wins. The network is dense but fattens depth edges and misses
// thin parts; SGBM is precise where it answers but has holes. The census cost is a measure both are judged
// by and neither was trained on. OpenCV types only; no libtorch, no ROS.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "mlg_stereo/matchers/guided_refinement.hpp"

namespace mlg_stereo {

struct SgbmFusionOptions {
  int window = 5;       // side (odd, 1..15) of the square the census cost is averaged over
  double margin = 1.0;  // SGBM wins where its mean cost is lower by more than this (census bits, 0..48)
};

struct SgbmFusion {
  cv::Mat disparity;  // CV_32FC1: SGBM's disparity where `from_sgbm` is 255, the estimate elsewhere
  cv::Mat from_sgbm;  // CV_8UC1
  int64_t sgbm_pixels = 0;
};

// left, right: CV_8UC1 grey, same size; estimate, sgbm: CV_32FC1 of that size in px (NaN = no estimate);
// census: the views' census_views() (guided_refinement.hpp), or null to compute it here (the same result).
// Throws std::invalid_argument naming the argument that is wrong.
SgbmFusion fuse_with_sgbm(const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate, const cv::Mat& sgbm,
                          const SgbmFusionOptions& options = {}, const CensusViews* census = nullptr);

struct SgbmAveragingOptions {
  double agreement_px = 4.0;  // averaged only where the two differ by less than this (px of the images)
  double sgbm_weight = 0.5;   // SGBM's share of the average, 0..1
  // ... and only where SGBM's window census cost is at most this above the disparity's (census bits; below 0
  // SGBM must match better by that much; -0.5 chosen on the selection set, docs/training.md)
  double census_margin = -0.5;
  int window = 5;  // side (odd, 1..15) of the square the census cost is averaged over
};

// Where SGBM answers, lies within agreement_px of `disparity` and matches well enough (its census cost,
// averaged over the window as in the fusion, at most census_margin above the disparity's): (1 - sgbm_weight)
// * disparity + sgbm_weight * SGBM; elsewhere `disparity` unchanged. Two matchers whose errors are partly
// independent: their mean is more precise than either where they agree (docs/training.md, "SGBM averaging");
// where they disagree by more, or SGBM matches worse, one of them is wrong and averaging would put both
// wrong. left, right: CV_8UC1 grey; disparity, sgbm: CV_32FC1 of that size, px (NaN = none); census as for
// fuse_with_sgbm. Throws std::invalid_argument naming the argument that is wrong.
cv::Mat average_with_sgbm(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity, const cv::Mat& sgbm,
                          const SgbmAveragingOptions& options = {}, const CensusViews* census = nullptr);

namespace detail {

// Per pixel, the Hamming distance of the 7x7 censuses at (x, y) and (x - round(d), y) for the field's own
// disparity d there; 48 (no match) where d is NaN, negative or points outside the right image. CV_32FC1.
cv::Mat census_cost_of_field(const std::vector<uint64_t>& census_left, const std::vector<uint64_t>& census_right,
                             const cv::Mat& field);

}  // namespace detail
}  // namespace mlg_stereo
