// Reading and writing images with errors that name the file, and conversion of the input encodings the
// matchers accept (CV_8UC1, CV_8UC3 BGR, CV_8UC4 BGRA, CV_16UC1) to the 8-bit grey or BGR they compute on.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace mlg_stereo {

// Reads an image as stored (cv::IMREAD_UNCHANGED by default, so 16-bit PNGs stay 16-bit). Throws
// std::runtime_error naming the file when it is missing, not a regular file, empty, or cannot be decoded.
cv::Mat read_image(const std::string& path, int imread_flags = -1);

// Writes with cv::imwrite; throws std::runtime_error naming the file when the write fails.
void write_image(const std::string& path, const cv::Mat& image);

// 8-bit single channel. 16UC1 is mapped linearly from the full 0..65535 range (as cv_bridge does), BGR and
// BGRA are converted to grey. Throws std::invalid_argument naming the type for other types.
cv::Mat to_grey8(const cv::Mat& image);

// 8-bit BGR, grey replicated. Same accepted types as to_grey8.
cv::Mat to_bgr8(const cv::Mat& image);

// cv::resize to `size` with the interpolation (cv::INTER_*); the image itself where it has that size already.
cv::Mat resized(const cv::Mat& image, const cv::Size& size, int interpolation);

// "8UC3" style name of an OpenCV type, for messages.
std::string type_name(int cv_type);

}  // namespace mlg_stereo
