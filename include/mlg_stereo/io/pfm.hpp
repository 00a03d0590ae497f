// Portable float map (PFM) as used by Middlebury and Scene Flow: header "Pf" (1 channel) or "PF" (3), then
// "W H", then a scale whose sign gives the byte order (< 0 little endian, > 0 big endian); float32 samples with
// rows stored bottom to top. Infinity marks unknown values in Middlebury ground truth.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace mlg_stereo {

// Returns CV_32FC1 or CV_32FC3 (channels in file order, no RGB/BGR swap), top row first. Parsing is strict:
// a bad magic, a non-positive size, a zero or non-finite scale, a missing separator or a data block that is
// not exactly W*H*C*4 bytes throws std::runtime_error naming the file and the problem.
cv::Mat read_pfm(const std::string& path);

// Writes CV_32FC1 ("Pf") or CV_32FC3 ("PF"), scale -1 (little endian) unless big_endian. NaN is written as
// +inf, the marker Middlebury's tools read as "unknown", so invalid pixels survive a round trip as inf.
// Throws std::invalid_argument for other types, std::runtime_error naming the file when writing fails.
void write_pfm(const std::string& path, const cv::Mat& image, bool big_endian = false);

}  // namespace mlg_stereo
