#include "mlg_stereo/io/ply.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "mlg_stereo/io/image_io.hpp"

namespace mlg_stereo {
namespace {

// One vertex as stored: 3 little-endian float32 then 3 uint8 (15 bytes, no padding).
constexpr std::size_t kVertexBytes = 3 * sizeof(float) + 3;

bool finite_point(const cv::Vec3f& p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

void check_little_endian_host() {
  const std::uint32_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  // Every platform this package targets is little endian; refuse rather than write a wrong file.
  if (first != 1) throw std::runtime_error("write_ply: big-endian hosts are not supported");
}

}  // namespace

std::size_t write_ply(const std::string& path, const cv::Mat& points, const cv::Mat& colors) {
  if (points.type() != CV_32FC3) throw std::invalid_argument("write_ply: points must be CV_32FC3 (" + path + ")");
  if (colors.size() != points.size()) {
    throw std::invalid_argument("write_ply: colours and points differ in size (" + path + ")");
  }
  check_little_endian_host();
  const cv::Mat bgr = to_bgr8(colors);
  std::vector<char> body;
  body.reserve(points.total() * kVertexBytes);
  std::size_t count = 0;
  for (int y = 0; y < points.rows; ++y) {
    const cv::Vec3f* p = points.ptr<cv::Vec3f>(y);
    const cv::Vec3b* c = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < points.cols; ++x) {
      if (!finite_point(p[x])) continue;
      const char* xyz = reinterpret_cast<const char*>(&p[x][0]);
      body.insert(body.end(), xyz, xyz + 3 * sizeof(float));
      const char rgb[3] = {static_cast<char>(c[x][2]), static_cast<char>(c[x][1]), static_cast<char>(c[x][0])};
      body.insert(body.end(), rgb, rgb + 3);
      ++count;
    }
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot open PLY file for writing: " + path);
  out << "ply\nformat binary_little_endian 1.0\ncomment written by mlg_stereo\n"
      << "element vertex " << count << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  out.write(body.data(), static_cast<std::streamsize>(body.size()));
  if (!out.flush()) throw std::runtime_error("cannot write PLY file: " + path);
  return count;
}

}  // namespace mlg_stereo
