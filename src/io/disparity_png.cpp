#include "mlg_stereo/io/disparity_png.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "mlg_stereo/io/image_io.hpp"

namespace mlg_stereo {
namespace {
constexpr double kScale = 256.0;  // KITTI: disparity = value / 256
}

cv::Mat encode_disparity_u16(const cv::Mat& disparity) {
  if (disparity.type() != CV_32FC1) throw std::invalid_argument("encode_disparity_u16: disparity must be CV_32FC1");
  cv::Mat encoded(disparity.size(), CV_16UC1);
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    auto* e = encoded.ptr<std::uint16_t>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      const double v = std::isfinite(d[x]) && d[x] > 0 ? std::round(d[x] * kScale) : 0.0;
      e[x] = static_cast<std::uint16_t>(std::min(v, 65535.0));
    }
  }
  return encoded;
}

cv::Mat decode_disparity_u16(const cv::Mat& encoded) {
  if (encoded.type() != CV_16UC1) throw std::invalid_argument("decode_disparity_u16: image must be CV_16UC1");
  cv::Mat disparity(encoded.size(), CV_32FC1);
  for (int y = 0; y < encoded.rows; ++y) {
    const auto* e = encoded.ptr<std::uint16_t>(y);
    float* d = disparity.ptr<float>(y);
    for (int x = 0; x < encoded.cols; ++x) {
      d[x] = e[x] == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(e[x] / kScale);
    }
  }
  return disparity;
}

void write_disparity_png(const std::string& path, const cv::Mat& disparity) {
  write_image(path, encode_disparity_u16(disparity));
}

cv::Mat read_disparity_png(const std::string& path) {
  const cv::Mat encoded = read_image(path, cv::IMREAD_UNCHANGED);
  if (encoded.type() != CV_16UC1) {
    throw std::runtime_error("not a KITTI disparity PNG (expected 16-bit single channel, got " +
                             type_name(encoded.type()) + "): " + path);
  }
  return decode_disparity_u16(encoded);
}

}  // namespace mlg_stereo
