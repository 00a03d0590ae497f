// What the core tests add to ../test_support.hpp: synthetic stereo pairs as OpenCV images.
#pragma once

#include <opencv2/core.hpp>

#include "../test_support.hpp"

namespace mlg_stereo {
namespace test {

// Random texture pair with constant disparity d: left(x) = right(x - d). type CV_8UC1 or CV_8UC3.
inline void make_shifted_pair(int width, int height, int d, int type, cv::Mat& left, cv::Mat& right,
                              unsigned seed = 7) {
  cv::Mat texture(height, width + d, type);
  cv::RNG rng(seed);
  rng.fill(texture, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(256));
  left = texture(cv::Rect(0, 0, width, height)).clone();
  right = texture(cv::Rect(d, 0, width, height)).clone();
}

}  // namespace test
}  // namespace mlg_stereo
