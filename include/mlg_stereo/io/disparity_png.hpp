// KITTI disparity PNG: 16-bit unsigned, value = round(d * 256), 0 = invalid.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace mlg_stereo {

// disparity: CV_32FC1 in pixels. NaN, inf and d <= 0 become 0 (invalid); values above 65535/256 are clamped.
// Disparities below 1/512 round to 0 and so read back as invalid, as in KITTI. Throws std::runtime_error naming
// the file when writing fails, std::invalid_argument for a non-CV_32FC1 input.
void write_disparity_png(const std::string& path, const cv::Mat& disparity);

// CV_32FC1 disparity in pixels, NaN where the file holds 0. Throws std::runtime_error naming the file when it
// is missing, unreadable or not a single-channel 16-bit image.
cv::Mat read_disparity_png(const std::string& path);

// The 16-bit encoding itself, for callers that publish rather than write (e.g. 16UC1 topics).
cv::Mat encode_disparity_u16(const cv::Mat& disparity);
cv::Mat decode_disparity_u16(const cv::Mat& encoded);

}  // namespace mlg_stereo
