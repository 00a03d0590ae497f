// Band-limited semi-global refinement: its aggregated costs against a brute-force SGM written from the
// textbook recursion over absolute disparities, and its result on a textured slanted plane with known
// sub-pixel disparity, starting from an estimate several pixels off.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "mlg_stereo/common/stage_names.hpp"
#include "mlg_stereo/matchers/frame_pipeline.hpp"
#include "mlg_stereo/matchers/guided_refinement.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "../test_support.hpp"

namespace mlg_stereo {
namespace {

constexpr int kDirs[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, 1}, {1, -1}, {-1, -1}};

// Hirschmueller's recursion, literally: L(p, d) = C(p, d) + min_d' (L(p - r, d') + P(|d - d'|)) - min L(p - r),
// P = 0, P1, P2, over the absolute disparities of each pixel's own band; a path restarts at the border and
// after a pixel without an estimate. Visits pixels in any order that has p - r before p (recursion + memo).
std::vector<uint16_t> brute_force_sgm(const std::vector<uint64_t>& cl, const std::vector<uint64_t>& cr,
                                      const detail::Band& band, int W, int H, const GuidedRefinementOptions& o) {
  auto cost = [&](int x, int y, int d) -> int {
    const int xr = x - d;
    if (d < 0 || xr < 0 || xr >= W) return 48;
    return __builtin_popcountll(cl[y * W + x] ^ cr[y * W + xr]);
  };
  std::vector<uint16_t> S(static_cast<size_t>(W) * H * band.lanes, 0);
  for (const auto& dir : kDirs) {
    std::vector<std::vector<int>> L(static_cast<size_t>(W) * H);
    std::function<const std::vector<int>&(int, int)> path = [&](int x, int y) -> const std::vector<int>& {
      auto& l = L[y * W + x];
      const int p = y * W + x;
      if (!l.empty() || band.count[p] == 0) return l;
      const int qx = x - dir[0], qy = y - dir[1], q = qy * W + qx;
      const bool has_q = qx >= 0 && qx < W && qy >= 0 && qy < H && band.count[q] > 0;
      std::vector<int> out(band.count[p]);
      for (int k = 0; k < band.count[p]; ++k) {
        const int d = band.low[p] + k;
        out[k] = cost(x, y, d);
        if (!has_q) continue;
        const auto& lq = path(qx, qy);
        int best = std::numeric_limits<int>::max(), lq_min = std::numeric_limits<int>::max();
        for (int kq = 0; kq < band.count[q]; ++kq) {
          const int jump = std::abs(d - (band.low[q] + kq));
          best = std::min(best, lq[kq] + (jump == 0 ? 0 : jump == 1 ? o.p1 : o.p2));
          lq_min = std::min(lq_min, lq[kq]);
        }
        out[k] += best - lq_min;
      }
      l = out;
      return l;
    };
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const auto& l = path(x, y);
        for (size_t k = 0; k < l.size(); ++k) S[(y * W + x) * band.lanes + k] += static_cast<uint16_t>(l[k]);
      }
    }
  }
  return S;
}

// Bands of different widths and offsets, as the window's extent makes them, and pixels without an estimate.
TEST(GuidedRefinement, BandCostsEqualBruteForceSgm) {
  const int W = 13, H = 9;
  std::mt19937_64 rng(7);
  std::vector<uint64_t> cl(W * H), cr(W * H);
  for (auto& c : cl) c = rng() & ((1ull << 48) - 1);
  for (auto& c : cr) c = rng() & ((1ull << 48) - 1);
  detail::Band band;
  band.lanes = 16;
  band.low.resize(W * H);
  band.count.resize(W * H);
  for (int i = 0; i < W * H; ++i) {
    band.low[i] = static_cast<int>(rng() % 9) - 2;  // some bands start below 0: those labels cannot match
    band.count[i] = 3 + static_cast<int>(rng() % 14);
  }
  band.count[3 * W + 4] = 0;  // a pixel without an estimate breaks every path through it
  band.count[0] = 0;
  band.low[5] = band.low[6] + 40;  // neighbours whose bands do not overlap
  GuidedRefinementOptions o;
  o.p1 = 5;
  o.p2 = 17;
  const auto S = detail::band_sgm_costs(cl, cr, band, W, H, o);
  const auto reference = brute_force_sgm(cl, cr, band, W, H, o);
  ASSERT_EQ(S.size(), reference.size());
  for (size_t i = 0; i < S.size(); ++i) ASSERT_EQ(S[i], reference[i]) << "pixel " << i / 16 << ", label " << i % 16;
}

// The band spans the estimate's extent over the window, widened by the radius.
TEST(GuidedRefinement, BandSpansTheWindowsEstimates) {
  cv::Mat estimate(9, 9, CV_32FC1, cv::Scalar(20.4f));
  estimate.at<float>(4, 6) = 31.6f;  // a foreground pixel two columns right of the centre
  estimate.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  GuidedRefinementOptions o;
  o.radius = 3;
  o.window = 2;
  const auto band = detail::band_around(estimate, o);
  EXPECT_EQ(band.lanes, 32);  // 2 * 3 + 1 + 16 labels
  EXPECT_EQ(band.low[4 * 9 + 4], 20 - 3);
  EXPECT_EQ(band.count[4 * 9 + 4], (32 + 3) - (20 - 3) + 1);
  EXPECT_EQ(band.low[4 * 9 + 1], 17);
  EXPECT_EQ(band.count[4 * 9 + 1], 21 + 3 - 17 + 1) << "the foreground pixel is 5 columns away";
  EXPECT_EQ(band.count[0], 0) << "no estimate, no band";
}

TEST(GuidedRefinement, CensusBitsAreDarkerNeighbours) {
  cv::Mat grey(5, 5, CV_8UC1, cv::Scalar(100));
  grey.at<uint8_t>(2, 3) = 50;  // right of the centre: darker
  const auto census = detail::census_7x7(grey);
  // Row-major over the 7x7 window without its centre, first neighbour in the top bit: (v=0, u=1) is the
  // 25th neighbour (21 above, 3 to the left), bit 47 - 24 = 23.
  EXPECT_EQ(census[2 * 5 + 2], 1ull << 23);
  // (0, 0): its clamped window sees the 50 only at (v=2, u=3), the 41st neighbour: bit 7.
  EXPECT_EQ(census[0], 1ull << 7);
}

TEST(GuidedRefinement, CensusEqualsABruteForceOneOnARandomImage) {
  cv::Mat grey(23, 37, CV_8UC1);  // narrower than the window's reach at the borders, no multiple of 16
  cv::randu(grey, 0, 256);
  grey(cv::Rect(5, 5, 8, 8)).setTo(77);  // equal neighbours: not darker
  const auto census = detail::census_7x7(grey);
  for (int y = 0; y < grey.rows; ++y) {
    for (int x = 0; x < grey.cols; ++x) {
      uint64_t bits = 0;
      for (int v = -3; v <= 3; ++v) {
        for (int u = -3; u <= 3; ++u) {
          if (u == 0 && v == 0) continue;
          const int yy = std::clamp(y + v, 0, grey.rows - 1), xx = std::clamp(x + u, 0, grey.cols - 1);
          bits = (bits << 1) | (grey.at<uint8_t>(yy, xx) < grey.at<uint8_t>(y, x) ? 1u : 0u);
        }
      }
      ASSERT_EQ(census[static_cast<size_t>(y) * grey.cols + x], bits) << x << ", " << y;
    }
  }
}

// A slanted plane d(x) = 6.3 + 0.02 x textured with smoothed noise: the right view samples the left at
// x - d with linear interpolation, so the true disparity is known to a fraction of a pixel everywhere.
void make_slanted_pair(cv::Mat& left, cv::Mat& right, cv::Mat& truth) {
  const int W = 240, H = 120;
  cv::Mat noise(H, W * 2, CV_32FC1);
  cv::randu(noise, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.2);
  cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
  truth = cv::Mat(H, W, CV_32FC1);
  cv::Mat map_x(H, W, CV_32FC1), map_y(H, W, CV_32FC1);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      truth.at<float>(y, x) = 6.3f + 0.02f * x;
      map_y.at<float>(y, x) = static_cast<float>(y);
    }
  }
  // right(xr) = left(xr + d at the left pixel xr + d): solve xl - d(xl) = xr for the plane, xl = (xr + 6.3) / 0.98.
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) map_x.at<float>(y, x) = static_cast<float>((x + 6.3) / 0.98) + 20.0f;
  }
  cv::Mat wide_left = noise(cv::Rect(20, 0, W, H)).clone();
  cv::Mat right_f;
  cv::remap(noise, right_f, map_x, map_y, cv::INTER_CUBIC);
  wide_left.convertTo(left, CV_8U);
  right_f.convertTo(right, CV_8U);
}

TEST(GuidedRefinement, RecoversSubPixelDisparityFromAnEstimateSeveralPixelsOff) {
  cv::Mat left, right, truth;
  make_slanted_pair(left, right, truth);
  cv::Mat estimate = truth.clone();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> off(-2.8f, 2.8f);
  for (int y = 0; y < estimate.rows; y += 8) {  // blocks of one error each, as a coarse estimate has
    for (int x = 0; x < estimate.cols; x += 8) estimate(cv::Rect(x, y, 8, 8) & cv::Rect(0, 0, estimate.cols, estimate.rows)) += off(rng);
  }
  const auto r = refine_in_band(left, right, estimate, GuidedRefinementOptions{});
  // Census-SGM's parabola locks a little towards whole pixels (mean error 0.13 px here), so the check is half
  // a pixel everywhere and a small mean, against an estimate that is within half a pixel on a fifth of them.
  int64_t interior = 0, close = 0, estimate_close = 0;
  double error_sum = 0;
  for (int y = 4; y < left.rows - 4; ++y) {
    for (int x = 16; x < left.cols - 4; ++x) {
      const float error = std::abs(r.disparity.at<float>(y, x) - truth.at<float>(y, x));
      ++interior;
      error_sum += error;
      close += error < 0.5f;
      estimate_close += std::abs(estimate.at<float>(y, x) - truth.at<float>(y, x)) < 0.5f;
    }
  }
  EXPECT_GT(close, 0.995 * interior) << "refined within 0.5 px";
  EXPECT_LT(error_sum / interior, 0.2) << "mean error, px";
  EXPECT_LT(estimate_close, 0.3 * interior) << "the estimate itself was not";
  EXPECT_GT(r.refined_pixels, static_cast<int64_t>(0.9 * left.total()));
}

// The mlg backend runs the refinement after the network: on the slanted plane the shipped model's output
// with refinement is within half a pixel almost everywhere and finer than without (radius 0).
TEST(GuidedRefinement, MlgBackendRefinesTheNetworksEstimate) {
  if (find_default_model().empty()) GTEST_SKIP() << "the shipped model is not installed beside this build";
  cv::Mat left, right, truth;
  make_slanted_pair(left, right, truth);
  MatcherSpec spec;
  spec.num_threads = 2;
  auto matcher = create_matcher(spec);
  MatchOptions options;
  options.max_disparity = 32;
  options.iterations = 8;
  options.learned_refinement = false;  // the band refinement's own effect (the learned one: test_aloe_accuracy)
  const auto refined = match_frame(*matcher, left, right, options).match.result;
  options.refinement_radius = 0;
  const auto network = match_frame(*matcher, left, right, options).match.result;
  EXPECT_TRUE(refined.stage_ms.count(kBandRefinementStage));
  EXPECT_FALSE(network.stage_ms.count(kBandRefinementStage));
  auto share_within = [&](const cv::Mat& d, float tolerance) {
    int64_t n = 0, close = 0;
    for (int y = 4; y < d.rows - 4; ++y) {
      for (int x = 16; x < d.cols - 4; ++x) ++n, close += std::abs(d.at<float>(y, x) - truth.at<float>(y, x)) < tolerance;
    }
    return static_cast<double>(close) / static_cast<double>(n);
  };
  // Measured: within 0.5 px 99.99 % refined, 97.7 % for the network alone; within 0.25 px 90 % and 67 %.
  EXPECT_GT(share_within(refined.disparity, 0.5f), 0.995);
  EXPECT_GT(share_within(refined.disparity, 0.25f), share_within(network.disparity, 0.25f) + 0.1)
      << "the network alone is coarser";
}

TEST(GuidedRefinement, KeepsTheEstimateWhereNothingMatchesDistinctly) {
  const cv::Mat flat(64, 96, CV_8UC1, cv::Scalar(128));
  cv::Mat estimate(64, 96, CV_32FC1, cv::Scalar(10.4f));
  estimate.at<float>(5, 50) = std::numeric_limits<float>::quiet_NaN();
  const auto r = refine_in_band(flat, flat, estimate, GuidedRefinementOptions{});
  EXPECT_EQ(r.refined_pixels, 0);
  EXPECT_EQ(cv::countNonZero(r.refined), 0);
  EXPECT_FLOAT_EQ(r.disparity.at<float>(30, 60), 10.4f);
  EXPECT_TRUE(std::isnan(r.disparity.at<float>(5, 50)));
  GuidedRefinementOptions off;
  off.radius = 0;
  EXPECT_EQ(refine_in_band(flat, flat, estimate, off).refined_pixels, 0);
}

TEST(GuidedRefinement, RejectsWrongInputsByName) {
  const cv::Mat grey(16, 16, CV_8UC1, cv::Scalar(0)), estimate(16, 16, CV_32FC1, cv::Scalar(1));
  EXPECT_NE(test::error_of([&] { refine_in_band(cv::Mat(16, 16, CV_8UC3), grey, estimate, {}); }).find("left"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { refine_in_band(grey, cv::Mat(8, 16, CV_8UC1), estimate, {}); }).find("right"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { refine_in_band(grey, grey, cv::Mat(16, 16, CV_8UC1), {}); }).find("estimate"),
            std::string::npos);
  GuidedRefinementOptions bad;
  bad.radius = 65;
  EXPECT_NE(test::error_of([&] { refine_in_band(grey, grey, estimate, bad); }).find("radius 65"), std::string::npos);
  bad = {};
  bad.p2 = bad.p1 - 1;
  EXPECT_NE(test::error_of([&] { refine_in_band(grey, grey, estimate, bad); }).find("p2"), std::string::npos);
}

}  // namespace
}  // namespace mlg_stereo
