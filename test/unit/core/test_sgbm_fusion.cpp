// The choice between the network's estimate and SGBM's disparity: its per-pixel census cost against a
// Hamming distance counted from the images' pixels directly, and the choice on a textured pair with an
// exactly known disparity where either candidate is wrong in a known region. The averaging with SGBM after
// the learned refinement against the rule computed pixel by pixel, and on errors of known spread.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "mlg_stereo/matchers/disparity_stages.hpp"
#include "mlg_stereo/matchers/guided_refinement.hpp"
#include "mlg_stereo/matchers/sgbm_fusion.hpp"
#include "../test_support.hpp"

namespace mlg_stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Fronto-parallel: right(x) = left(x + 9), so left(x) = right(x - 9): the true disparity is exactly 9 px
// wherever x >= 9.
constexpr int kTrue = 9;
void make_pair(cv::Mat& left, cv::Mat& right) {
  cv::Mat noise(80, 160 + kTrue, CV_8UC1);
  cv::randu(noise, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(3, 3), 0.8);
  left = noise(cv::Rect(0, 0, 160, 80)).clone();
  right = noise(cv::Rect(kTrue, 0, 160, 80)).clone();
}

// Bits of the 7x7 census that differ between (x, y) in `a` and (x - d, y) in `b`, from the pixels (borders
// clamped), without the census words.
int hamming_from_pixels(const cv::Mat& a, const cv::Mat& b, int x, int y, int d) {
  const auto at = [](const cv::Mat& m, int u, int v) {
    return m.at<uint8_t>(std::clamp(v, 0, m.rows - 1), std::clamp(u, 0, m.cols - 1));
  };
  int differ = 0;
  for (int v = -3; v <= 3; ++v) {
    for (int u = -3; u <= 3; ++u) {
      if (u == 0 && v == 0) continue;
      const bool bit_a = at(a, x + u, y + v) < at(a, x, y), bit_b = at(b, x - d + u, y + v) < at(b, x - d, y);
      differ += bit_a != bit_b;
    }
  }
  return differ;
}

TEST(SgbmFusion, FieldCostIsTheCensusHammingDistanceAtTheRoundedDisparity) {
  cv::Mat left, right;
  make_pair(left, right);
  cv::Mat field(left.size(), CV_32FC1);
  cv::randu(field, -2.0, 30.0);
  field.at<float>(5, 50) = kNaN;
  field.at<float>(6, 3) = 7.2f;  // points left of the right image's first column
  const cv::Mat cost = detail::census_cost_of_field(detail::census_7x7(left), detail::census_7x7(right), field);
  for (int y = 0; y < left.rows; y += 7) {
    for (int x = 0; x < left.cols; x += 3) {
      const float d = field.at<float>(y, x);
      const long di = std::lround(d);
      const float expected = di < 0 || di > x ? 48.0f : static_cast<float>(hamming_from_pixels(left, right, x, y, di));
      ASSERT_EQ(cost.at<float>(y, x), expected) << "at (" << x << ", " << y << "), d " << d;
    }
  }
  EXPECT_EQ(cost.at<float>(5, 50), 48.0f) << "no disparity, no match";
  EXPECT_EQ(cost.at<float>(6, 3), 48.0f);
}

TEST(SgbmFusion, TakesSgbmWhereItMatchesBetterAndKeepsTheEstimateElsewhere) {
  cv::Mat left, right;
  make_pair(left, right);
  cv::Mat estimate(left.size(), CV_32FC1, cv::Scalar(kTrue + 0.2f)), sgbm(left.size(), CV_32FC1, cv::Scalar(kTrue - 0.1f));
  const cv::Rect estimate_wrong(40, 20, 30, 30), sgbm_wrong(100, 20, 30, 30), sgbm_hole(40, 55, 30, 20);
  estimate(estimate_wrong).setTo(kTrue + 6.0f);
  sgbm(sgbm_wrong).setTo(kTrue - 5.0f);
  sgbm(sgbm_hole).setTo(kNaN);
  estimate(cv::Rect(10, 60, 8, 8)).setTo(kNaN);  // a hole of the estimate where SGBM answers

  const SgbmFusion out = fuse_with_sgbm(left, right, estimate, sgbm);
  const auto inside = [](const cv::Rect& r, int x, int y) { return r.contains(cv::Point(x, y)); };
  for (int y = 0; y < left.rows; ++y) {
    for (int x = kTrue + 6; x < left.cols; ++x) {  // columns where every candidate can match
      const float d = out.disparity.at<float>(y, x);
      const bool interior_of = [&] {
        for (const auto& r : {estimate_wrong, sgbm_wrong, sgbm_hole}) {
          const cv::Rect core(r.x + 3, r.y + 3, r.width - 6, r.height - 6);  // the 5x5 window inside the region
          if (inside(core, x, y)) return true;
        }
        return false;
      }();
      if (inside(estimate_wrong, x, y) && interior_of) {
        ASSERT_EQ(d, kTrue - 0.1f) << "SGBM's right answer replaces the wrong estimate at (" << x << ", " << y << ")";
        ASSERT_EQ(out.from_sgbm.at<uint8_t>(y, x), 255);
      } else if ((inside(sgbm_wrong, x, y) || inside(sgbm_hole, x, y)) && interior_of) {
        ASSERT_EQ(d, kTrue + 0.2f) << "the estimate stays where SGBM is wrong or absent at (" << x << ", " << y << ")";
        ASSERT_EQ(out.from_sgbm.at<uint8_t>(y, x), 0);
      }
    }
  }
  // Where both are right (within 0.3 px: the same integer disparity, the same cost) the estimate stays: SGBM
  // has to be better by the margin.
  EXPECT_EQ(out.disparity.at<float>(10, 80), kTrue + 0.2f);
  EXPECT_EQ(out.disparity.at<float>(63, 13), kTrue - 0.1f) << "SGBM fills the estimate's hole";
  EXPECT_EQ(out.sgbm_pixels, cv::countNonZero(out.from_sgbm));
  EXPECT_GT(out.sgbm_pixels, 24 * 24);
}

TEST(SgbmFusion, RejectsWrongInputsNamingThem) {
  cv::Mat left, right;
  make_pair(left, right);
  const cv::Mat estimate(left.size(), CV_32FC1, cv::Scalar(5.0f));
  test::expect_error([&] { fuse_with_sgbm(left, right, estimate, cv::Mat(10, 10, CV_32FC1)); }, "fuse_with_sgbm: sgbm",
                     {"CV_32FC1"});
  test::expect_error([&] { fuse_with_sgbm(left, right, cv::Mat(left.size(), CV_8UC1), estimate); },
                     "fuse_with_sgbm: estimate", {"CV_32FC1"});
  cv::Mat colour;
  cv::cvtColor(left, colour, cv::COLOR_GRAY2BGR);
  test::expect_error([&] { fuse_with_sgbm(colour, right, estimate, estimate); }, "fuse_with_sgbm: left", {"CV_8UC1"});
  SgbmFusionOptions even;
  even.window = 4;
  test::expect_error([&] { fuse_with_sgbm(left, right, estimate, estimate, even); }, "fuse_with_sgbm: window 4", {"odd"});
  SgbmFusionOptions negative;
  negative.margin = -1;
  test::expect_error([&] { fuse_with_sgbm(left, right, estimate, estimate, negative); }, "fuse_with_sgbm: margin",
                     {"0..48"});
}

// The window mean of the census cost of `field` at (x, y), borders replicated, from the pixels directly.
double window_cost_from_pixels(const cv::Mat& left, const cv::Mat& right, const cv::Mat& field, int x, int y,
                               int window) {
  double sum = 0;
  for (int v = -window / 2; v <= window / 2; ++v) {
    for (int u = -window / 2; u <= window / 2; ++u) {
      const int xx = std::clamp(x + u, 0, field.cols - 1), yy = std::clamp(y + v, 0, field.rows - 1);
      const float d = field.at<float>(yy, xx);
      const long di = std::isfinite(d) ? std::lround(d) : -1;
      sum += di < 0 || di > xx ? 48 : hamming_from_pixels(left, right, xx, yy, static_cast<int>(di));
    }
  }
  return sum / (window * window);
}

// Against the rule computed pixel by pixel in double from the images: the mean where both are finite, closer
// than the limit (a difference equal to it is not closer) and SGBM's window cost at most the margin above
// the disparity's; the disparity untouched elsewhere, NaN never spread.
TEST(SgbmAveraging, MeanOnlyWhereSgbmAnswersCloseAndMatchesAboutAsWell) {
  cv::Mat left, right;
  make_pair(left, right);
  cv::Mat disparity(left.size(), CV_32FC1), sgbm(left.size(), CV_32FC1), noise(left.size(), CV_32FC1);
  cv::randu(disparity, kTrue - 1.5, kTrue + 1.5);
  cv::randu(noise, -3.0, 3.0);
  sgbm = disparity + noise;
  sgbm(cv::Rect(100, 0, 40, 80)).setTo(kTrue + 0.2f);  // right where the disparity is noisy: matches better
  disparity.at<float>(3, 40) = kNaN;
  sgbm.at<float>(5, 60) = kNaN;
  SgbmAveragingOptions o;
  o.agreement_px = 2.0;
  o.sgbm_weight = 0.25;
  const cv::Mat out = average_with_sgbm(left, right, disparity, sgbm, o);
  cv::Mat candidate = disparity.clone();
  sgbm.copyTo(candidate, sgbm == sgbm);
  int averaged = 0, gated = 0;
  for (int y = 0; y < out.rows; y += 3) {
    for (int x = 0; x < out.cols; x += 2) {
      const double d = disparity.at<float>(y, x), s = sgbm.at<float>(y, x), got = out.at<float>(y, x);
      const bool close = std::isfinite(d) && std::isfinite(s) && std::abs(d - s) < o.agreement_px;
      const bool as_well = window_cost_from_pixels(left, right, candidate, x, y, o.window) <=
                           window_cost_from_pixels(left, right, disparity, x, y, o.window) + o.census_margin;
      gated += close && !as_well;
      if (close && as_well) {
        ++averaged;
        ASSERT_NEAR(got, 0.75 * d + 0.25 * s, 1e-5) << "at (" << x << ", " << y << ")";
      } else if (std::isnan(d)) {
        ASSERT_TRUE(std::isnan(got)) << "at (" << x << ", " << y << ")";
      } else {
        ASSERT_EQ(got, static_cast<float>(d)) << "at (" << x << ", " << y << ")";
      }
    }
  }
  // Both parts of the rule decide somewhere.
  EXPECT_GT(averaged, 100);
  EXPECT_GT(gated, 100);
}

// Two estimates whose errors are independent: the mean's error is about 1/sqrt(2) of either's (no gate).
TEST(SgbmAveraging, IndependentErrorsShrinkByTheSquareRootOfTwo) {
  cv::Mat left, right;
  make_pair(left, right);
  cv::Mat truth(left.size(), CV_32FC1, cv::Scalar(30.0f)), a(truth.size(), CV_32FC1), b(truth.size(), CV_32FC1);
  cv::randn(a, 0.0, 0.4);
  cv::randn(b, 0.0, 0.4);
  a += truth;
  b += truth;
  SgbmAveragingOptions o;
  o.agreement_px = 10.0;
  o.census_margin = 48.0;  // every cost difference passes
  const cv::Mat mean = average_with_sgbm(left, right, a, b, o);
  const double rms_a = cv::norm(a, truth, cv::NORM_L2), rms_mean = cv::norm(mean, truth, cv::NORM_L2);
  EXPECT_NEAR(rms_mean / rms_a, 1.0 / std::sqrt(2.0), 0.03);
}

TEST(SgbmAveraging, RejectsWrongInputsNamingThem) {
  cv::Mat left, right;
  make_pair(left, right);
  const cv::Mat d(left.size(), CV_32FC1, cv::Scalar(1.0f));
  test::expect_error([&] { average_with_sgbm(left, right, d, cv::Mat(10, 11, CV_32FC1)); },
                     "average_with_sgbm: sgbm", {"CV_32FC1"});
  test::expect_error([&] { average_with_sgbm(left, right, cv::Mat(left.size(), CV_8UC1), d); },
                     "average_with_sgbm: disparity", {"CV_32FC1"});
  SgbmAveragingOptions negative;
  negative.agreement_px = -1.0;
  test::expect_error([&] { average_with_sgbm(left, right, d, d, negative); }, "average_with_sgbm: agreement_px",
                     {"below 0"});
  SgbmAveragingOptions heavy;
  heavy.sgbm_weight = 1.5;
  test::expect_error([&] { average_with_sgbm(left, right, d, d, heavy); }, "average_with_sgbm: sgbm_weight", {"0..1"});
}

}  // namespace
}  // namespace mlg_stereo

namespace mlg_stereo {
namespace {

bool same_pixels(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         std::equal(a.datastart, a.dataend, b.datastart);  // NaN-safe: compares the bytes
}

// The census a frame computes once and hands to the band refinement, the fusion and the averaging gives each
// the result it computes on its own, to the byte; one of the wrong size is refused naming the function.
TEST(CensusViews, HandedInGivesEachStageItsOwnResult) {
  cv::Mat left, right;
  make_pair(left, right);
  cv::Mat estimate(left.size(), CV_32FC1), sgbm(left.size(), CV_32FC1);
  cv::randu(estimate, kTrue - 3.0, kTrue + 3.0);
  cv::randu(sgbm, kTrue - 2.0, kTrue + 2.0);
  sgbm(cv::Rect(30, 10, 20, 20)).setTo(kNaN);
  const CensusViews census = census_views(left, right);
  EXPECT_EQ(census.left, detail::census_7x7(left));
  EXPECT_EQ(census.right, detail::census_7x7(right));
  GuidedRefinementOptions band;
  const auto refined = refine_in_band(left, right, estimate, band, &census);
  EXPECT_GT(refined.refined_pixels, 1000);
  EXPECT_TRUE(same_pixels(refined.disparity, refine_in_band(left, right, estimate, band).disparity));
  const auto fused = fuse_with_sgbm(left, right, estimate, sgbm, {}, &census);
  EXPECT_GT(fused.sgbm_pixels, 1000);
  EXPECT_TRUE(same_pixels(fused.disparity, fuse_with_sgbm(left, right, estimate, sgbm).disparity));
  const cv::Mat averaged = average_with_sgbm(left, right, estimate, sgbm, {}, &census);
  EXPECT_FALSE(same_pixels(averaged, estimate));
  EXPECT_TRUE(same_pixels(averaged, average_with_sgbm(left, right, estimate, sgbm)));

  const CensusViews small = census_views(left(cv::Rect(0, 0, 80, 40)).clone(), right(cv::Rect(0, 0, 80, 40)).clone());
  for (const auto& call : std::vector<std::pair<std::string, std::function<void()>>>{
           {"refine_in_band", [&] { refine_in_band(left, right, estimate, band, &small); }},
           {"fuse_with_sgbm", [&] { fuse_with_sgbm(left, right, estimate, sgbm, {}, &small); }},
           {"average_with_sgbm", [&] { average_with_sgbm(left, right, estimate, sgbm, {}, &small); }}}) {
    try {
      call.second();
      ADD_FAILURE() << call.first << " took a census of 80x40 for 160x80 views";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(call.first + ": census of 80x40"), std::string::npos) << e.what();
    }
  }
}

// A frame's census is made once while it holds the same views and made again for new ones.
TEST(CensusViews, FrameCensusIsKeptForTheSameViewsOnly) {
  cv::Mat left, right;
  make_pair(left, right);
  StageFrame frame;
  frame.grey_left = left;
  frame.grey_right = right;
  const CensusViews* first = &frame_census(frame);
  EXPECT_EQ(first, &frame_census(frame));
  EXPECT_EQ(first->left, detail::census_7x7(left));
  cv::Mat other;
  cv::flip(left, other, 1);  // a new buffer, as the upsampling's views are
  frame.grey_left = other;
  const CensusViews& again = frame_census(frame);
  EXPECT_EQ(again.left, detail::census_7x7(other));
  EXPECT_NE(again.left, detail::census_7x7(left));
  EXPECT_EQ(again.right, detail::census_7x7(right));
}

}  // namespace
}  // namespace mlg_stereo
