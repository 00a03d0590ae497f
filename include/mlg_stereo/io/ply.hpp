// Coloured point clouds as binary little-endian PLY (MeshLab, CloudCompare, Open3D read it).
#pragma once

#include <cstddef>
#include <string>

#include <opencv2/core.hpp>

namespace mlg_stereo {

// points: CV_32FC3 (X, Y, Z); colors: same size, CV_8UC3 BGR (CV_8UC1 grey also accepted). Points with a
// non-finite coordinate are skipped. Writes float x, y, z and uchar red, green, blue per vertex. Returns the
// number of vertices written. Throws std::invalid_argument on bad inputs, std::runtime_error naming the file
// when writing fails.
std::size_t write_ply(const std::string& path, const cv::Mat& points, const cv::Mat& colors);

}  // namespace mlg_stereo
