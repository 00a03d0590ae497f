#include "mlg_stereo/matchers/guided_upsampling.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "mlg_stereo/common/cpu_isa.hpp"
#include "mlg_stereo/common/parallel_rows.hpp"

#if MLG_AVX2_KERNELS
#include <immintrin.h>
#endif

namespace mlg_stereo {
namespace {

constexpr int kMaxRadius = 3;
constexpr int kMaxTaps = 2 * kMaxRadius + 1;

// Along one axis: for each output coordinate, the matched coordinates of its taps and their spatial weights,
// by tap, then coordinate (index[k][x]): the layout the vectorised pass loads 16 coordinates at a time from.
struct AxisTaps {
  std::vector<int> nearest;  // the matched coordinate nearest neighbour takes (as cv::resize's INTER_NEAREST)
  std::array<std::vector<int32_t>, kMaxTaps> index;
  std::array<std::vector<float>, kMaxTaps> weight;
};

AxisTaps axis_taps(int out_size, int small_size, int radius, double sigma) {
  AxisTaps taps;
  taps.nearest.resize(out_size);
  for (int k = 0; k < 2 * radius + 1; ++k) {
    taps.index[k].resize(out_size);
    taps.weight[k].resize(out_size);
  }
  const double step = static_cast<double>(small_size) / out_size;
  for (int x = 0; x < out_size; ++x) {
    const double u = (x + 0.5) * step - 0.5;  // pixel centres line up, as cv::resize's
    const int centre = static_cast<int>(std::lround(u));
    taps.nearest[x] = std::min(static_cast<int>(std::floor(x * step)), small_size - 1);
    for (int k = 0; k < 2 * radius + 1; ++k) {
      const int i = centre - radius + k;
      taps.index[k][x] = std::clamp(i, 0, small_size - 1);
      // A tap clamped onto the border is the border pixel again: weigh it by where it truly is.
      const double d = i < 0 || i >= small_size ? radius + 1.0 : i - u;
      taps.weight[k][x] = static_cast<float>(std::exp(-d * d / (2 * sigma * sigma)));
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

#if MLG_AVX2_KERNELS
// One output row's matched rows and taps, for the vectorised pass.
struct RowTaps {
  const uint8_t* guide = nullptr;  // the output row of the full-size guide
  int cols = 0, small_cols = 0, taps = 0;
  std::array<const float*, kMaxTaps> d{}, c{};  // matched rows of disparity and confidence (c[0] null: none)
  std::array<const int32_t*, kMaxTaps> s{};     // matched rows of the small guide, widened to int32
  std::array<float, kMaxTaps> wy{};
  const AxisTaps* xs = nullptr;
  const float* range = nullptr;  // 256 weights by grey-level difference
  float *d_out = nullptr, *c_out = nullptr;
};

// GCC 12's AVX-512 headers start unmasked operations from _mm512_undefined_ps, which -Wmaybe-uninitialized
// reports at every inlined call: a false positive of the headers, silenced here only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
// Lane i: row[base + rel_i], from the pixels valid marks (the rest read as 0 and are never picked).
MLG_AVX512 inline __m512 load16(const float* row, int base, __mmask16 valid, __m512i rel) {
  return _mm512_permutexvar_ps(rel, _mm512_maskz_loadu_ps(valid, row + base));
}

// 16 output pixels at a time, each as the portable loop's edge case computes it (which, where the window is one
// surface without holes, is its single-surface average too): the candidates' weights, the best-weighted
// candidate's disparity, then the sums over the candidates on its surface, in the same order and with explicit
// rounding so that no multiply-add is fused, so each lane equals the portable loop to the bit. Lanes whose
// nearest pixel is a hole come out as garbage: the caller overwrites them. 16 consecutive outputs take at most
// 16 consecutive matched pixels per tap (the output is at least the matched size), so a load and a permutation
// replace a gather; the range weight is a gather from its table. Returns how many leading pixels of the row
// it wrote (a multiple of 16).
MLG_AVX512 int average16(const RowTaps& r, float same_surface) {
  constexpr int exact = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
  const int end = r.cols / 16 * 16;
  const bool with_confidence = r.c[0] != nullptr;
  const __m512 surface_px = _mm512_set1_ps(same_surface);
  for (int x0 = 0; x0 < end; x0 += 16) {
    const __m512i g = _mm512_cvtepu8_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(r.guide + x0)));
    __m512i rel[kMaxTaps];  // each lane's matched pixel, from the tap's first one
    __m512 wx[kMaxTaps];
    std::array<int, kMaxTaps> base;
    std::array<__mmask16, kMaxTaps> valid;  // the matched pixels from base that lie inside the row
    for (int kx = 0; kx < r.taps; ++kx) {
      const int32_t* index = r.xs->index[kx].data() + x0;
      base[kx] = index[0];
      rel[kx] = _mm512_sub_epi32(_mm512_loadu_si512(index), _mm512_set1_epi32(base[kx]));
      wx[kx] = _mm512_loadu_ps(r.xs->weight[kx].data() + x0);
      valid[kx] = static_cast<__mmask16>((1u << std::min(16, r.small_cols - base[kx])) - 1);
    }
    // The candidates' weights and disparities; the best-weighted one (the first of equals) among the estimates.
    __m512 w[kMaxTaps * kMaxTaps], d[kMaxTaps * kMaxTaps];
    __m512 best_w = _mm512_set1_ps(-1.0f), best_d = _mm512_setzero_ps();  // weights are > 0
    for (int ky = 0, k = 0; ky < r.taps; ++ky) {
      const __m512 wy = _mm512_set1_ps(r.wy[ky]);
      for (int kx = 0; kx < r.taps; ++kx, ++k) {
        d[k] = load16(r.d[ky], base[kx], valid[kx], rel[kx]);
        const __m512i s = _mm512_permutexvar_epi32(rel[kx], _mm512_maskz_loadu_epi32(valid[kx], r.s[ky] + base[kx]));
        const __m512 range = _mm512_i32gather_ps(_mm512_abs_epi32(_mm512_sub_epi32(g, s)), r.range, 4);
        w[k] = _mm512_mul_round_ps(_mm512_mul_round_ps(wy, wx[kx], exact), range, exact);
        const __mmask16 better = _mm512_cmp_ps_mask(d[k], d[k], _CMP_ORD_Q) & _mm512_cmp_ps_mask(w[k], best_w, _CMP_GT_OQ);
        best_w = _mm512_mask_mov_ps(best_w, better, w[k]);
        best_d = _mm512_mask_mov_ps(best_d, better, d[k]);
      }
    }
    // The sums over the candidates within same_surface of it (a hole's NaN compares false: left out).
    __m512 sum_w = _mm512_setzero_ps(), sum_d = _mm512_setzero_ps(), sum_c = _mm512_setzero_ps();
    for (int ky = 0, k = 0; ky < r.taps; ++ky) {
      for (int kx = 0; kx < r.taps; ++kx, ++k) {
        const __m512 distance = _mm512_abs_ps(_mm512_sub_round_ps(d[k], best_d, exact));
        const __mmask16 on = _mm512_cmp_ps_mask(distance, surface_px, _CMP_LE_OQ);
        sum_w = _mm512_mask_add_round_ps(sum_w, on, sum_w, w[k], exact);
        sum_d = _mm512_mask_add_round_ps(sum_d, on, sum_d, _mm512_mul_round_ps(w[k], d[k], exact), exact);
        if (with_confidence) {
          const __m512 c = load16(r.c[ky], base[kx], valid[kx], rel[kx]);
          sum_c = _mm512_mask_add_round_ps(sum_c, on, sum_c, _mm512_mul_round_ps(w[k], c, exact), exact);
        }
      }
    }
    _mm512_storeu_ps(r.d_out + x0, _mm512_div_round_ps(sum_d, sum_w, exact));
    if (with_confidence) _mm512_storeu_ps(r.c_out + x0, _mm512_div_round_ps(sum_c, sum_w, exact));
  }
  return end;
}
#pragma GCC diagnostic pop
#endif

// One output row: for each pixel the candidates with their joint weights; the best-weighted one names the
// surface, and the candidates on it are averaged.
class RowUpsampler {
 public:
  RowUpsampler(const cv::Mat& disparity, const cv::Mat& confidence, const cv::Mat& guide_small, const cv::Mat& guide,
               const GuidedUpsamplingOptions& o, GuidedUpsampling& out)
      : disparity_(disparity), confidence_(confidence), guide_small_(guide_small), guide_(guide), out_(out),
        xs_(axis_taps(guide.cols, disparity.cols, o.radius, o.sigma_space)),
        ys_(axis_taps(guide.rows, disparity.rows, o.radius, o.sigma_space)), taps_(2 * o.radius + 1),
        same_surface_(static_cast<float>(o.same_surface_px)), flat_(flat_windows(disparity, o)),
        vectorised_(o.vectorised && cpu_has_avx512f()) {
    if (vectorised_) guide_small.convertTo(guide_small32_, CV_32S);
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
      const int j = ys_.index[ky][y];
      d_rows[ky] = disparity_.ptr<float>(j);
      s_rows[ky] = guide_small_.ptr<uint8_t>(j);
      if (with_confidence) c_rows[ky] = confidence_.ptr<float>(j);
    }
    const float* nearest_row = disparity_.ptr<float>(ys_.nearest[y]);
    const uint8_t* flat_row = flat_.ptr<uint8_t>(ys_.index[taps_ / 2][y]);
    const int vectorised_until = vectorised(y, d_rows, c_rows, d_out, c_out);
    std::array<float, kMaxTaps * kMaxTaps> cand_d, cand_c, cand_w;
    for (int x = 0; x < guide_.cols; ++x) {
      // A hole stays a hole, exactly where nearest neighbour would keep it: nothing is invented.
      if (std::isnan(nearest_row[xs_.nearest[x]])) {
        d_out[x] = nan;
        if (c_out) c_out[x] = 0.0f;
        continue;
      }
      if (x < vectorised_until) continue;  // already averaged, to the bit as below
      const int g = g_row[x];
      if (flat_row[xs_.index[taps_ / 2][x]]) {  // one surface, no hole: every candidate counts
        float sum_w = 0, sum_d = 0, sum_c = 0;
        for (int ky = 0; ky < taps_; ++ky) {
          const float wy = ys_.weight[ky][y];
          for (int kx = 0; kx < taps_; ++kx) {
            const int i = xs_.index[kx][x];
            const float w = wy * xs_.weight[kx][x] * range_weight_[std::abs(g - s_rows[ky][i])];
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
        const float wy = ys_.weight[ky][y];
        for (int kx = 0; kx < taps_; ++kx) {
          const int i = xs_.index[kx][x];
          const float d = d_rows[ky][i];
          if (std::isnan(d)) continue;
          const float w = wy * xs_.weight[kx][x] * range_weight_[std::abs(g - s_rows[ky][i])];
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
  // The vectorised pass over output row y where the CPU and the options allow it: how many leading pixels it
  // wrote (0 if none).
  int vectorised(int y, const std::array<const float*, kMaxTaps>& d_rows,
                 const std::array<const float*, kMaxTaps>& c_rows, float* d_out, float* c_out) const {
#if MLG_AVX2_KERNELS
    if (!vectorised_) return 0;
    RowTaps r;
    r.guide = guide_.ptr<uint8_t>(y);
    r.cols = guide_.cols;
    r.small_cols = disparity_.cols;
    r.taps = taps_;
    for (int ky = 0; ky < taps_; ++ky) {
      r.d[ky] = d_rows[ky];
      r.c[ky] = c_rows[ky];
      r.s[ky] = guide_small32_.ptr<int32_t>(ys_.index[ky][y]);
      r.wy[ky] = ys_.weight[ky][y];
    }
    r.xs = &xs_;
    r.range = range_weight_.data();
    r.d_out = d_out;
    r.c_out = c_out;
    return average16(r, same_surface_);
#else
    (void)y, (void)d_rows, (void)c_rows, (void)d_out, (void)c_out;
    return 0;
#endif
  }

  const cv::Mat &disparity_, &confidence_, &guide_small_, &guide_;
  GuidedUpsampling& out_;
  AxisTaps xs_, ys_;
  int taps_;
  float same_surface_;
  cv::Mat flat_;  // CV_8UC1 of the disparity's size
  bool vectorised_;
  cv::Mat guide_small32_;  // CV_32SC1: guide_small widened, for the vectorised pass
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
  // Rows are independent: libtorch's threads share them out (the node's frame is otherwise idle here).
  parallel_rows(guide.rows, [&](int begin, int end) {
    for (int y = begin; y < end; ++y) row(y);
  });
  return out;
}

}  // namespace mlg_stereo
