// False-colour rendering of disparity maps for viewing (turbo ramp: near = red, far = blue).
#pragma once

#include <opencv2/core.hpp>

namespace mlg_stereo {

// The given quantile (0..1] of the finite values of a CV_32FC1 image (0.5: their median; 0.99: a maximum
// that one outlier does not move); 0 when none is finite.
double finite_quantile(const cv::Mat& image, double quantile);

// disparity: CV_32FC1. Returns CV_8UC3 (BGR): 0..max_value mapped onto the turbo ramp (values outside are
// clamped), NaN/inf black. max_value <= 0 uses finite_quantile(disparity, 0.99), so one outlier does not darken the image.
cv::Mat colorize_disparity(const cv::Mat& disparity, double max_value = 0.0);

// Error map for evaluation, CV_8UC3 (BGR), from CV_32FC1 prediction and ground truth (NaN = none): no
// ground truth black; a hole (no prediction) magenta; otherwise |error| < 0.5 px dark green, < 1 green,
// < 2 yellow, < 3 orange, >= 3 red, so the Middlebury bad-x thresholds read off the colours. Throws
// std::invalid_argument when the sizes or types differ.
cv::Mat colorize_disparity_error(const cv::Mat& prediction, const cv::Mat& ground_truth);

}  // namespace mlg_stereo
