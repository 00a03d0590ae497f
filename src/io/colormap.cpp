#include "mlg_stereo/io/colormap.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace mlg_stereo {

double finite_quantile(const cv::Mat& disparity, double quantile) {
  if (disparity.type() != CV_32FC1) throw std::invalid_argument("finite_quantile: image must be CV_32FC1");
  if (!(quantile > 0.0 && quantile <= 1.0)) throw std::invalid_argument("finite_quantile: quantile must be in (0, 1]");
  std::vector<float> values;
  values.reserve(disparity.total());
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      if (std::isfinite(d[x])) values.push_back(d[x]);
    }
  }
  if (values.empty()) return 0.0;
  // Lower nearest rank, so that a lone outlier at the top is not the maximum.
  const auto k = static_cast<std::size_t>(std::floor(quantile * static_cast<double>(values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

cv::Mat colorize_disparity(const cv::Mat& disparity, double max_value) {
  if (disparity.type() != CV_32FC1) throw std::invalid_argument("colorize_disparity: disparity must be CV_32FC1");
  if (max_value <= 0.0) max_value = finite_quantile(disparity, 0.99);
  if (max_value <= 0.0) max_value = 1.0;  // nothing valid or all zero: any range gives the same picture
  cv::Mat index(disparity.size(), CV_8UC1);
  cv::Mat invalid(disparity.size(), CV_8UC1);
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    auto* idx = index.ptr<unsigned char>(y);
    auto* bad = invalid.ptr<unsigned char>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      const bool ok = std::isfinite(d[x]);
      const double t = ok ? std::clamp(d[x] / max_value, 0.0, 1.0) : 0.0;
      idx[x] = static_cast<unsigned char>(std::lround(t * 255.0));
      bad[x] = ok ? 0 : 255;
    }
  }
  cv::Mat color;
  cv::applyColorMap(index, color, cv::COLORMAP_TURBO);  // fixed, perceptually ordered ramp
  color.setTo(cv::Scalar::all(0), invalid);
  return color;
}

cv::Mat colorize_disparity_error(const cv::Mat& prediction, const cv::Mat& ground_truth) {
  if (prediction.type() != CV_32FC1 || ground_truth.type() != CV_32FC1 || prediction.size() != ground_truth.size()) {
    throw std::invalid_argument("colorize_disparity_error: prediction and ground truth must be CV_32FC1 of one size");
  }
  static const cv::Vec3b kNoTruth(0, 0, 0), kHole(255, 0, 255);
  static const float kBounds[] = {0.5f, 1.0f, 2.0f, 3.0f};
  static const cv::Vec3b kBands[] = {{0, 100, 0}, {0, 200, 0}, {0, 230, 230}, {0, 140, 255}, {0, 0, 255}};
  cv::Mat out(prediction.size(), CV_8UC3);
  for (int y = 0; y < out.rows; ++y) {
    const float* p = prediction.ptr<float>(y);
    const float* g = ground_truth.ptr<float>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < out.cols; ++x) {
      if (!std::isfinite(g[x])) {
        o[x] = kNoTruth;
      } else if (!std::isfinite(p[x])) {
        o[x] = kHole;
      } else {
        const float e = std::abs(p[x] - g[x]);
        int band = 0;
        while (band < 4 && e >= kBounds[band]) ++band;
        o[x] = kBands[band];
      }
    }
  }
  return out;
}

}  // namespace mlg_stereo
