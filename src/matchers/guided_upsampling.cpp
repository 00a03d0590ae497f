#include "mlg_stereo/matchers/guided_upsampling.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace mlg_stereo {
namespace {

constexpr int kMaxRadius = 3;
constexpr int kMaxTaps = 2 * kMaxRadius + 1;

// Along one axis: for each output coordinate, the matched coordinates of its taps and their spatial weights.
struct AxisTaps {
  std::vector<int> nearest;  // the matched coordinate nearest neighbour takes (as cv::resize's INTER_NEAREST)
  std::vector<std::array<int, kMaxTaps>> index;
  std::vector<std::array<float, kMaxTaps>> weight;
};

AxisTaps axis_taps(int out_size, int small_size, int radius, double sigma) {
  AxisTaps taps;
  taps.nearest.resize(out_size);
  taps.index.resize(out_size);
  taps.weight.resize(out_size);
  const double step = static_cast<double>(small_size) / out_size;
  for (int x = 0; x < out_size; ++x) {
    const double u = (x + 0.5) * step - 0.5;  // pixel centres line up, as cv::resize's
    const int centre = static_cast<int>(std::lround(u));
    taps.nearest[x] = std::min(static_cast<int>(std::floor(x * step)), small_size - 1);
    for (int k = 0; k < 2 * radius + 1; ++k) {
      const int i = centre - radius + k;
      taps.index[x][k] = std::clamp(i, 0, small_size - 1);
      // A tap clamped onto the border is the border pixel again: weigh it by where it truly is.
      const double d = i < 0 || i >= small_size ? radius + 1.0 : i - u;
      taps.weight[x][k] = static_cast<float>(std::exp(-d * d / (2 * sigma * sigma)));
    }
  }
  return taps;
}

void check(const cv::Mat& disparity, const cv::Mat& confidence, const cv::Mat& guide_small, const cv::Mat& guide,
           const GuidedUpsamplingOptions& o) {
  if (disparity.empty() || disparity.type() != CV_32FC1)
    throw std::invalid_argument("guided_upsample: disparity must be a non-empty CV_32FC1 image");
  if (!confidence.empty() && (confidence.type() != CV_32FC1 || confidence.size() != disparity.size()))
    throw std::invalid_argument("guided_upsample: confidence must be empty or CV_32FC1 of the disparity's size");
  if (guide_small.type() != CV_8UC1 || guide_small.size() != disparity.size())
    throw std::invalid_argument("guided_upsample: guide_small must be CV_8UC1 of the disparity's size");
  if (guide.type() != CV_8UC1 || guide.cols < disparity.cols || guide.rows < disparity.rows)
    throw std::invalid_argument("guided_upsample: guide must be CV_8UC1, at least the disparity's size");
  if (o.radius < 1 || o.radius > kMaxRadius)
    throw std::invalid_argument("guided_upsample: radius " + std::to_string(o.radius) + " outside 1.." +
                                std::to_string(kMaxRadius));
  if (!(o.sigma_space > 0) || !(o.sigma_range > 0) || !(o.same_surface_px >= 0))
    throw std::invalid_argument("guided_upsample: sigma_space and sigma_range must be > 0, same_surface_px >= 0");
}

}  // namespace

GuidedUpsampling guided_upsample(const cv::Mat& disparity, const cv::Mat& confidence, const cv::Mat& guide_small,
                                 const cv::Mat& guide, const GuidedUpsamplingOptions& o) {
  check(disparity, confidence, guide_small, guide, o);
  const AxisTaps xs = axis_taps(guide.cols, disparity.cols, o.radius, o.sigma_space);
  const AxisTaps ys = axis_taps(guide.rows, disparity.rows, o.radius, o.sigma_space);
  std::array<float, 256> range_weight;  // by the grey levels' absolute difference
  for (int d = 0; d < 256; ++d) {
    // Floored so that a pixel unlike all its candidates still weighs them by distance (the nearest wins).
    range_weight[d] = std::max(1e-20f, static_cast<float>(std::exp(-d * d / (2 * o.sigma_range * o.sigma_range))));
  }
  const bool with_confidence = !confidence.empty();
  const int taps = 2 * o.radius + 1;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto same_surface = static_cast<float>(o.same_surface_px);

  GuidedUpsampling out;
  out.disparity.create(guide.size(), CV_32FC1);
  if (with_confidence) out.confidence.create(guide.size(), CV_32FC1);
  std::array<float, kMaxTaps * kMaxTaps> cand_d, cand_c, cand_w;
  for (int y = 0; y < guide.rows; ++y) {
    const uint8_t* g_row = guide.ptr<uint8_t>(y);
    float* d_out = out.disparity.ptr<float>(y);
    float* c_out = with_confidence ? out.confidence.ptr<float>(y) : nullptr;
    for (int x = 0; x < guide.cols; ++x) {
      // A hole stays a hole, exactly where nearest neighbour would keep it: nothing is invented.
      if (std::isnan(disparity.at<float>(ys.nearest[y], xs.nearest[x]))) {
        d_out[x] = nan;
        if (c_out) c_out[x] = 0.0f;
        continue;
      }
      // The candidates, with their joint weights; the best-weighted one names the surface.
      int n = 0, best = -1;
      for (int ky = 0; ky < taps; ++ky) {
        const int j = ys.index[y][ky];
        const float* d_row = disparity.ptr<float>(j);
        const uint8_t* s_row = guide_small.ptr<uint8_t>(j);
        const float* c_row = with_confidence ? confidence.ptr<float>(j) : nullptr;
        for (int kx = 0; kx < taps; ++kx) {
          const int i = xs.index[x][kx];
          const float d = d_row[i];
          if (std::isnan(d)) continue;
          const float w = ys.weight[y][ky] * xs.weight[x][kx] * range_weight[std::abs(g_row[x] - s_row[i])];
          cand_d[n] = d;
          cand_w[n] = w;
          if (c_row) cand_c[n] = c_row[i];
          if (best < 0 || w > cand_w[best]) best = n;
          ++n;
        }
      }
      double sum_w = 0, sum_d = 0, sum_c = 0;
      for (int k = 0; k < n; ++k) {
        if (std::abs(cand_d[k] - cand_d[best]) > same_surface) continue;
        sum_w += cand_w[k];
        sum_d += cand_w[k] * cand_d[k];
        if (c_out) sum_c += cand_w[k] * cand_c[k];
      }
      d_out[x] = static_cast<float>(sum_d / sum_w);
      if (c_out) c_out[x] = static_cast<float>(sum_c / sum_w);
    }
  }
  return out;
}

}  // namespace mlg_stereo
