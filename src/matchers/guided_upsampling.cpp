#include "mlg_stereo/matchers/guided_upsampling.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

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

// 1 where a matched pixel's window of candidates holds no hole and spans at most same_surface_px: there the
// surface test passes for every candidate, and one pass does. (OpenCV's `a != a` is false at NaN; `a == a` is
// false there too, as IEEE says: the holes are where the latter fails.)
cv::Mat flat_windows(const cv::Mat& disparity, const GuidedUpsamplingOptions& o) {
  const cv::Mat box = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * o.radius + 1, 2 * o.radius + 1));
  cv::Mat holes = ~(disparity == disparity), lowest = disparity.clone(), highest = disparity.clone();
  lowest.setTo(std::numeric_limits<float>::max(), holes);
  highest.setTo(std::numeric_limits<float>::lowest(), holes);
  cv::erode(lowest, lowest, box, {-1, -1}, 1, cv::BORDER_REPLICATE);
  cv::dilate(highest, highest, box, {-1, -1}, 1, cv::BORDER_REPLICATE);
  cv::dilate(holes, holes, box, {-1, -1}, 1, cv::BORDER_REPLICATE);
  cv::Mat flat = (highest - lowest <= o.same_surface_px) & ~holes;
  return flat;
}

// One output row: for each pixel the candidates with their joint weights; the best-weighted one names the
// surface, and the candidates on it are averaged.
class RowUpsampler {
 public:
  RowUpsampler(const cv::Mat& disparity, const cv::Mat& confidence, const cv::Mat& guide_small, const cv::Mat& guide,
               const GuidedUpsamplingOptions& o, GuidedUpsampling& out)
      : disparity_(disparity), confidence_(confidence), guide_small_(guide_small), guide_(guide), out_(out),
        xs_(axis_taps(guide.cols, disparity.cols, o.radius, o.sigma_space)),
        ys_(axis_taps(guide.rows, disparity.rows, o.radius, o.sigma_space)), taps_(2 * o.radius + 1),
        same_surface_(static_cast<float>(o.same_surface_px)), flat_(flat_windows(disparity, o)) {
    for (int d = 0; d < 256; ++d) {
      // Floored so that a pixel unlike all its candidates still weighs them by distance (the nearest wins).
      range_weight_[d] = std::max(1e-20f, static_cast<float>(std::exp(-d * d / (2 * o.sigma_range * o.sigma_range))));
    }
  }

  void operator()(int y) const {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const bool with_confidence = !confidence_.empty();
    const uint8_t* g_row = guide_.ptr<uint8_t>(y);
    float* d_out = out_.disparity.ptr<float>(y);
    float* c_out = with_confidence ? out_.confidence.ptr<float>(y) : nullptr;
    std::array<const float*, kMaxTaps> d_rows{}, c_rows{};
    std::array<const uint8_t*, kMaxTaps> s_rows{};
    for (int ky = 0; ky < taps_; ++ky) {
      const int j = ys_.index[y][ky];
      d_rows[ky] = disparity_.ptr<float>(j);
      s_rows[ky] = guide_small_.ptr<uint8_t>(j);
      if (with_confidence) c_rows[ky] = confidence_.ptr<float>(j);
    }
    const float* nearest_row = disparity_.ptr<float>(ys_.nearest[y]);
    const uint8_t* flat_row = flat_.ptr<uint8_t>(ys_.index[y][taps_ / 2]);
    std::array<float, kMaxTaps * kMaxTaps> cand_d, cand_c, cand_w;
    for (int x = 0; x < guide_.cols; ++x) {
      // A hole stays a hole, exactly where nearest neighbour would keep it: nothing is invented.
      if (std::isnan(nearest_row[xs_.nearest[x]])) {
        d_out[x] = nan;
        if (c_out) c_out[x] = 0.0f;
        continue;
      }
      const int g = g_row[x];
      if (flat_row[xs_.index[x][taps_ / 2]]) {  // one surface, no hole: every candidate counts
        float sum_w = 0, sum_d = 0, sum_c = 0;
        for (int ky = 0; ky < taps_; ++ky) {
          const float wy = ys_.weight[y][ky];
          for (int kx = 0; kx < taps_; ++kx) {
            const int i = xs_.index[x][kx];
            const float w = wy * xs_.weight[x][kx] * range_weight_[std::abs(g - s_rows[ky][i])];
            sum_w += w;
            sum_d += w * d_rows[ky][i];
            if (c_out) sum_c += w * c_rows[ky][i];
          }
        }
        d_out[x] = sum_d / sum_w;
        if (c_out) c_out[x] = sum_c / sum_w;
        continue;
      }
      int n = 0, best = 0;
      for (int ky = 0; ky < taps_; ++ky) {
        const float wy = ys_.weight[y][ky];
        for (int kx = 0; kx < taps_; ++kx) {
          const int i = xs_.index[x][kx];
          const float d = d_rows[ky][i];
          if (std::isnan(d)) continue;
          const float w = wy * xs_.weight[x][kx] * range_weight_[std::abs(g - s_rows[ky][i])];
          cand_d[n] = d;
          cand_w[n] = w;
          if (c_out) cand_c[n] = c_rows[ky][i];
          if (w > cand_w[best]) best = n;
          ++n;
        }
      }
      float sum_w = 0, sum_d = 0, sum_c = 0;
      const float surface = cand_d[best];
      for (int k = 0; k < n; ++k) {
        if (std::abs(cand_d[k] - surface) > same_surface_) continue;
        sum_w += cand_w[k];
        sum_d += cand_w[k] * cand_d[k];
        if (c_out) sum_c += cand_w[k] * cand_c[k];
      }
      d_out[x] = sum_d / sum_w;
      if (c_out) c_out[x] = sum_c / sum_w;
    }
  }

 private:
  const cv::Mat &disparity_, &confidence_, &guide_small_, &guide_;
  GuidedUpsampling& out_;
  AxisTaps xs_, ys_;
  int taps_;
  float same_surface_;
  cv::Mat flat_;  // CV_8UC1 of the disparity's size
  std::array<float, 256> range_weight_;  // by the grey levels' absolute difference
};

}  // namespace

GuidedUpsampling guided_upsample(const cv::Mat& disparity, const cv::Mat& confidence, const cv::Mat& guide_small,
                                 const cv::Mat& guide, const GuidedUpsamplingOptions& o) {
  check(disparity, confidence, guide_small, guide, o);
  GuidedUpsampling out;
  out.disparity.create(guide.size(), CV_32FC1);
  if (!confidence.empty()) out.confidence.create(guide.size(), CV_32FC1);
  const RowUpsampler row(disparity, confidence, guide_small, guide, o, out);
  // Rows are independent: OpenCV's thread pool shares them out (the node's frame is otherwise idle here).
  cv::parallel_for_(cv::Range(0, guide.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) row(y);
  });
  return out;
}

}  // namespace mlg_stereo
