#include "mlg_stereo/matchers/guided_refinement.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "mlg_stereo/common/parallel_rows.hpp"

namespace mlg_stereo {
namespace {

constexpr int kCensusBits = 48;
constexpr uint8_t kNoMatchCost = kCensusBits;  // the matched point lies outside the right image
constexpr int kMaxP2 = 200;  // keeps real path values (<= 48 + p2) below the unused lanes' cost
constexpr int kDirections[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, 1}, {1, -1}, {-1, -1}};

void validate(const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate, const GuidedRefinementOptions& o) {
  if (left.empty() || left.type() != CV_8UC1) throw std::invalid_argument("refine_in_band: left must be CV_8UC1");
  if (right.size() != left.size() || right.type() != CV_8UC1) {
    throw std::invalid_argument("refine_in_band: right must be CV_8UC1 of the left's size");
  }
  if (estimate.size() != left.size() || estimate.type() != CV_32FC1) {
    throw std::invalid_argument("refine_in_band: estimate must be CV_32FC1 of the left's size");
  }
  if (o.radius < 0 || o.radius > ranges::kMaxRefinementRadius) {
    throw std::invalid_argument("refine_in_band: radius " + std::to_string(o.radius) + " outside 0.." +
                                std::to_string(ranges::kMaxRefinementRadius));
  }
  if (o.window < 0 || o.window > 16) {
    throw std::invalid_argument("refine_in_band: window " + std::to_string(o.window) + " outside 0..16");
  }
  if (o.max_spread < 0 || o.max_spread > 32) {
    throw std::invalid_argument("refine_in_band: max_spread " + std::to_string(o.max_spread) + " outside 0..32");
  }
  if (o.p1 < 0 || o.p2 < o.p1 || o.p2 > kMaxP2) {
    throw std::invalid_argument("refine_in_band: penalties need 0 <= p1 <= p2 <= " + std::to_string(kMaxP2) + ", got p1 " +
                                std::to_string(o.p1) + ", p2 " + std::to_string(o.p2));
  }
  if (!(o.uniqueness >= 0)) throw std::invalid_argument("refine_in_band: uniqueness must be >= 0");
}

// Per pixel, L lanes (16, 32 or 48, at least the band's count, so that the loops below vectorise): lanes
// k < count hold the band's labels, the rest a cost no path ever chooses, so every loop runs over all lanes
// without branches.
constexpr uint8_t kUnusedLaneCost = 255;  // > any real path value (48 + p2 <= 248), so never a path's minimum
constexpr int16_t kOutsideBand = 16000;    // neighbour labels beyond the band, in the padded row buffers

int lanes_for(int K) { return K <= 16 ? 16 : K <= 32 ? 32 : 48; }

// Buffers kept between one thread's calls: a stream of frames of one size then allocates, and page-faults,
// nothing (a fresh 10-40 MB each frame cost more system time than the matching itself).
struct Workspace {
  std::vector<uint8_t> cost;
  std::vector<std::vector<int16_t>> sums;
};

Workspace& workspace() {
  thread_local Workspace w;
  return w;
}

// One row of band_match_costs. Cloned for the popcnt instruction: without it __builtin_popcountll is a library
// call per label.
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target_clones("popcnt", "default")))
#endif
void match_costs_row(const uint64_t* cl, const uint64_t* cr, const int* low, const int* count, int W, int L,
                     uint8_t* cost) {
  for (int x = 0; x < W; ++x) {
    uint8_t* c = cost + static_cast<size_t>(x) * L;
    for (int k = 0; k < count[x]; ++k) {
      const int d = low[x] + k, xr = x - d;
      c[k] = (d < 0 || xr < 0 || xr >= W) ? kNoMatchCost : static_cast<uint8_t>(__builtin_popcountll(cl[x] ^ cr[xr]));
    }
  }
}

// C[(y * W + x) * L + k]: Hamming distance of the censuses at (x, y) and (x - d, y), d = low + k, k < count.
void band_match_costs(const std::vector<uint64_t>& cl, const std::vector<uint64_t>& cr, const detail::Band& band,
                      int W, int H, std::vector<uint8_t>& cost) {
  const int L = band.lanes;
  cost.assign(static_cast<size_t>(W) * H * L, kUnusedLaneCost);
  parallel_rows(H, [&](int begin, int end) {
    for (int y = begin; y < end; ++y) {
      const size_t p = static_cast<size_t>(y) * W;
      match_costs_row(&cl[p], &cr[p], &band.low[p], &band.count[p], W, L, &cost[p * L]);
    }
  });
}

// One SGM step over all lanes: L(p, k) = C(p, k) + min(Lq(k'), Lq(k' +- 1) + P1, min Lq + P2) - min Lq, where
// k' = k + delta is the label of the same disparity at the previous pixel q of the path (delta = low(p) -
// low(q)); a label beyond q's own count finds an unused lane there, as good as outside q's band. `q` points at Lq inside a buffer padded with kOutsideBand by L + 1 lanes on both sides, so that
// every shifted read is in bounds. Returns min_k L(p, k).
template <int L>
inline int16_t path_step(const uint8_t* __restrict c, const int16_t* __restrict q, int16_t q_min, int delta, int16_t p1, int16_t p2,
                         int16_t* __restrict out) {
  const int16_t jump = static_cast<int16_t>(q_min + p2);
  int16_t out_min = kOutsideBand;
  if (delta > L || delta < -L) {  // no label of q lies in p's band
    for (int k = 0; k < L; ++k) out[k] = static_cast<int16_t>(c[k] + p2), out_min = std::min(out_min, out[k]);
    return out_min;
  }
  const int16_t* same = q + delta;
  for (int k = 0; k < L; ++k) {
    const int16_t step = static_cast<int16_t>(std::min(same[k - 1], same[k + 1]) + p1);
    const int16_t best = std::min(std::min(same[k], step), jump);
    out[k] = static_cast<int16_t>(c[k] + best - q_min);
  }
  for (int k = 0; k < L; ++k) out_min = std::min(out_min, out[k]);
  return out_min;
}

// Adds one path direction's L to S, sweeping rows in the direction's vertical order and each row in its
// horizontal order; a pixel without an estimate ends the path, the next one starts it anew.
template <int L>
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target_clones("avx2", "default")))
#endif
void add_path(const std::vector<uint8_t>& cost, const detail::Band& band, int W, int H, int dx, int dy,
              const GuidedRefinementOptions& o, std::vector<int16_t>& S) {
  constexpr int kStride = 3 * L + 2;  // one pixel's lanes with L + 1 padding lanes each side
  std::vector<int16_t> prev_row(static_cast<size_t>(W) * kStride, kOutsideBand), row(prev_row);
  std::vector<int16_t> prev_min(W, -1), row_min(W, -1);  // -1: no path value there
  const auto p1 = static_cast<int16_t>(o.p1), p2 = static_cast<int16_t>(o.p2);
  const int y0 = dy >= 0 ? 0 : H - 1, y_step = dy >= 0 ? 1 : -1;
  const int x0 = dx >= 0 ? 0 : W - 1, x_step = dx >= 0 ? 1 : -1;
  for (int y = y0; y >= 0 && y < H; y += y_step) {
    for (int x = x0; x >= 0 && x < W; x += x_step) {
      const size_t p = static_cast<size_t>(y) * W + x;
      if (band.count[p] == 0) {
        row_min[x] = -1;
        continue;
      }
      int16_t* out = &row[static_cast<size_t>(x) * kStride + L + 1];
      const uint8_t* c = &cost[p * L];
      const int qx = x - dx, qy = y - dy;
      const bool inside = qx >= 0 && qx < W && qy >= 0 && qy < H;
      // The previous pixel's values: this row's (horizontal paths) or the last row's.
      const auto& q_row = dy == 0 ? row : prev_row;
      const int16_t q_min = !inside ? -1 : (dy == 0 ? row_min[qx] : prev_min[qx]);
      if (q_min < 0) {
        int16_t m = kOutsideBand;
        for (int k = 0; k < L; ++k) out[k] = c[k], m = std::min(m, out[k]);
        row_min[x] = m;
      } else {
        const int delta = band.low[p] - band.low[static_cast<size_t>(qy) * W + qx];
        row_min[x] = path_step<L>(c, &q_row[static_cast<size_t>(qx) * kStride + L + 1], q_min, delta, p1, p2, out);
      }
      int16_t* s = &S[p * L];
      for (int k = 0; k < L; ++k) s[k] = static_cast<int16_t>(s[k] + out[k]);
    }
    std::swap(prev_row, row);
    std::swap(prev_min, row_min);
  }
}

// S with L lanes a pixel, the eight paths in as many groups as threads, each group with its own sum.
template <int L>
const std::vector<int16_t>& sgm_lanes(const std::vector<uint8_t>& cost, const detail::Band& band, int W, int H,
                                      const GuidedRefinementOptions& o, Workspace& ws) {
  const size_t n = static_cast<size_t>(W) * H * L;
  const int groups = std::clamp(at::get_num_threads(), 1, 8);
  auto& sums = ws.sums;
  sums.resize(groups);
  for (auto& s : sums) s.assign(n, 0);
  parallel_rows(groups, [&](int begin, int end) {
    for (int g = begin; g < end; ++g) {
      for (int dir = g; dir < 8; dir += groups) {
        add_path<L>(cost, band, W, H, kDirections[dir][0], kDirections[dir][1], o, sums[g]);
      }
    }
  });
  for (int g = 1; g < groups; ++g) {
    for (size_t i = 0; i < n; ++i) sums[0][i] = static_cast<int16_t>(sums[0][i] + sums[g][i]);
  }
  return sums[0];
}

// The aggregated costs with band.lanes lanes a pixel, in this thread's workspace: valid until its next call.
const std::vector<int16_t>& aggregated_costs(const std::vector<uint64_t>& cl, const std::vector<uint64_t>& cr,
                                             const detail::Band& band, int W, int H,
                                             const GuidedRefinementOptions& o) {
  Workspace& ws = workspace();
  band_match_costs(cl, cr, band, W, H, ws.cost);
  switch (band.lanes) {
    case 16: return sgm_lanes<16>(ws.cost, band, W, H, o, ws);
    case 32: return sgm_lanes<32>(ws.cost, band, W, H, o, ws);
    case 48: return sgm_lanes<48>(ws.cost, band, W, H, o, ws);
    default: throw std::invalid_argument("band_sgm_costs: lanes must be 16, 32 or 48");
  }
}

// The chosen disparity of one pixel from its aggregated costs over the band low .. low + count - 1, or NaN
// when the choice is not trustworthy: on the band's edge, not distinct from the costs beyond its neighbours,
// or matched outside the right image.
float choose(const int16_t* s, int count, int low, int x, double uniqueness) {
  int k_best = 0;
  for (int k = 1; k < count; ++k) k_best = s[k] < s[k_best] ? k : k_best;
  if (k_best == 0 || k_best == count - 1) return std::numeric_limits<float>::quiet_NaN();
  int second = std::numeric_limits<int>::max();
  for (int k = 0; k < count; ++k) {
    if (std::abs(k - k_best) > 1) second = std::min(second, static_cast<int>(s[k]));
  }
  if (second <= s[k_best] * (1.0 + uniqueness)) return std::numeric_limits<float>::quiet_NaN();
  const int d = low + k_best;
  if (d < 1 || x - d - 1 < 0) return std::numeric_limits<float>::quiet_NaN();
  const double left = s[k_best - 1], mid = s[k_best], right = s[k_best + 1];
  const double curvature = left + right - 2.0 * mid;
  const double offset = curvature > 0 ? (left - right) / (2.0 * curvature) : 0.0;  // parabola's vertex
  return static_cast<float>(d + std::clamp(offset, -0.5, 0.5));
}

// One row of census_7x7 from the padded image (row y of the image is padded row y + 3): neighbours row-major,
// the first in the highest bit.
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#endif
void census_row(const cv::Mat& padded, int y, int W, uint64_t* __restrict out) {
  const uint8_t* __restrict centre = padded.ptr<uint8_t>(y + 3) + 3;
  for (int x = 0; x < W; ++x) out[x] = 0;
  for (int v = -3; v <= 3; ++v) {
    const uint8_t* __restrict r = padded.ptr<uint8_t>(y + 3 + v) + 3;
    for (int u = -3; u <= 3; ++u) {
      if (u == 0 && v == 0) continue;
      for (int x = 0; x < W; ++x) out[x] = (out[x] << 1) | (r[x + u] < centre[x] ? 1u : 0u);
    }
  }
}

}  // namespace

namespace detail {

std::vector<uint64_t> census_7x7(const cv::Mat& grey) {
  const int W = grey.cols, H = grey.rows;
  std::vector<uint64_t> out(static_cast<size_t>(W) * H);
  // Rows padded by 3 replicated pixels a side: the window's clamped border becomes plain reads, and each of
  // the 48 neighbours is one pass over the row, which the compiler vectorises.
  cv::Mat padded;
  cv::copyMakeBorder(grey, padded, 3, 3, 3, 3, cv::BORDER_REPLICATE);
  parallel_rows(H, [&](int begin, int end) {
    for (int y = begin; y < end; ++y) census_row(padded, y, W, &out[static_cast<size_t>(y) * W]);
  });
  return out;
}

Band band_around(const cv::Mat& estimate, const GuidedRefinementOptions& o) {
  Band band;
  const int L = lanes_for(2 * o.radius + 1 + (o.window > 0 ? o.max_spread : 0));
  band.lanes = L;
  band.low.assign(estimate.total(), 0);
  band.count.assign(estimate.total(), 0);
  // The estimate's extent over the window (holes left out): where the network blurs a depth edge, both
  // sides' disparities lie within it.
  cv::Mat lo = estimate.clone(), hi = estimate.clone();
  cv::patchNaNs(lo, 1e9);
  cv::patchNaNs(hi, -1e9);
  if (o.window > 0) {
    const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * o.window + 1, 2 * o.window + 1));
    cv::erode(lo, lo, kernel, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
    cv::dilate(hi, hi, kernel, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  }
  for (int y = 0; y < estimate.rows; ++y) {
    const float *e = estimate.ptr<float>(y), *l = lo.ptr<float>(y), *h = hi.ptr<float>(y);
    for (int x = 0; x < estimate.cols; ++x) {
      if (!std::isfinite(e[x]) || e[x] < 0) continue;
      const size_t p = static_cast<size_t>(y) * estimate.cols + x;
      int low = static_cast<int>(std::floor(std::max(0.0f, l[x]))) - o.radius;
      int high = static_cast<int>(std::ceil(h[x])) + o.radius;
      if (high - low + 1 > L) {  // wider than the lanes: the part centred on the pixel's own estimate
        low = static_cast<int>(std::lround(e[x])) - L / 2;
        high = low + L - 1;
      }
      band.low[p] = low;
      band.count[p] = high - low + 1;
    }
  }
  return band;
}

std::vector<uint16_t> band_sgm_costs(const std::vector<uint64_t>& census_left,
                                     const std::vector<uint64_t>& census_right, const Band& band, int width,
                                     int height, const GuidedRefinementOptions& options) {
  const size_t n = static_cast<size_t>(width) * height;
  if (census_left.size() != n || census_right.size() != n || band.low.size() != n || band.count.size() != n) {
    throw std::invalid_argument("band_sgm_costs: census and band sizes differ from width x height");
  }
  const auto& lanes = aggregated_costs(census_left, census_right, band, width, height, options);
  std::vector<uint16_t> S(n * band.lanes, 0);
  for (size_t p = 0; p < n; ++p) {
    for (int k = 0; k < band.count[p]; ++k) S[p * band.lanes + k] = static_cast<uint16_t>(lanes[p * band.lanes + k]);
  }
  return S;
}

}  // namespace detail

CensusViews census_views(const cv::Mat& left, const cv::Mat& right) {
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1 || left.size() != right.size() || left.empty()) {
    throw std::invalid_argument("census_views: left and right must be CV_8UC1 of one size");
  }
  return CensusViews{detail::census_7x7(left), detail::census_7x7(right), left.cols, left.rows};
}

const CensusViews& census_or_own(const char* caller, const cv::Mat& left, const cv::Mat& right,
                                 const CensusViews* census, CensusViews& own) {
  if (!census) return own = census_views(left, right);
  const size_t n = static_cast<size_t>(left.cols) * left.rows;
  if (census->width != left.cols || census->height != left.rows || census->left.size() != n ||
      census->right.size() != n) {
    throw std::invalid_argument(std::string(caller) + ": census of " + std::to_string(census->width) + "x" +
                                std::to_string(census->height) + " for views of " + std::to_string(left.cols) + "x" +
                                std::to_string(left.rows));
  }
  return *census;
}

GuidedRefinement refine_in_band(const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate,
                                const GuidedRefinementOptions& options, const CensusViews* census) {
  validate(left, right, estimate, options);
  GuidedRefinement out;
  out.disparity = estimate.clone();
  out.refined = cv::Mat::zeros(estimate.size(), CV_8UC1);
  if (options.radius == 0) return out;
  const int W = left.cols, H = left.rows;
  const auto band = detail::band_around(estimate, options);
  // Named, not temporaries: the costs live in the thread's workspace, and g++ 14 warns of a dangling
  // reference when a reference-returning call takes temporaries.
  CensusViews own;
  const CensusViews& c = census_or_own("refine_in_band", left, right, census, own);
  const auto& S = aggregated_costs(c.left, c.right, band, W, H, options);
  parallel_rows(H, [&](int begin, int end) {  // rows are independent
    for (int y = begin; y < end; ++y) {
      float* d = out.disparity.ptr<float>(y);
      uint8_t* m = out.refined.ptr<uint8_t>(y);
      for (int x = 0; x < W; ++x) {
        const size_t p = static_cast<size_t>(y) * W + x;
        if (band.count[p] == 0) continue;
        const float chosen = choose(&S[p * band.lanes], band.count[p], band.low[p], x, options.uniqueness);
        if (std::isnan(chosen)) continue;
        d[x] = chosen;
        m[x] = 255;
      }
    }
  });
  out.refined_pixels = cv::countNonZero(out.refined);
  return out;
}

}  // namespace mlg_stereo
