// Enlarging a half-size disparity to the input's size: against scenes whose full-size disparity is known
// exactly. A depth edge that falls inside a matched pixel lands on the image's edge when guided, where nearest
// neighbour puts it on the matched grid; a slanted plane comes out without nearest neighbour's steps; the holes
// are nearest neighbour's, and the stage scales the disparity to input pixels.
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "mlg_stereo/matchers/disparity_stages.hpp"
#include "mlg_stereo/matchers/guided_upsampling.hpp"
#include "mlg_stereo/common/cpu_isa.hpp"
#include "synthetic_pairs.hpp"

namespace mlg_stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The full-size truth sampled at the centres of the half-size pixels, in half-size px (what a matcher at
// scale 0.5 would answer if it were exact).
cv::Mat half_size_truth(const cv::Mat& truth) {
  cv::Mat small(truth.rows / 2, truth.cols / 2, CV_32FC1);
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x) small.at<float>(y, x) = truth.at<float>(2 * y, 2 * x + 1) / 2;
  return small;
}

cv::Mat half_size_view(const cv::Mat& grey) {
  cv::Mat small;
  cv::resize(grey, small, cv::Size(grey.cols / 2, grey.rows / 2), 0, 0, cv::INTER_AREA);
  return small;
}

// Through the stage, as the frame pipeline runs it: disparity in input px.
cv::Mat upsample(const cv::Mat& small_disparity, const cv::Mat& small_grey, const cv::Mat& grey, bool guided) {
  StageFrame frame;
  frame.disparity = small_disparity.clone();
  frame.grey_left = frame.grey_right = small_grey;
  frame.input_left = frame.input_right = grey;
  frame.max_disparity = 32;
  MatchOptions options;
  options.guided_upsampling = guided;
  run_stages({upsampling_stage()}, frame, options, nullptr);
  EXPECT_EQ(frame.disparity.size(), grey.size());
  EXPECT_EQ(frame.max_disparity, 64);
  EXPECT_EQ(frame.grey_left.size(), grey.size());
  return frame.disparity;
}

int pixels_off(const cv::Mat& disparity, const cv::Mat& truth, double tolerance) {
  int off = 0;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x)
      if (!(std::abs(disparity.at<float>(y, x) - truth.at<float>(y, x)) <= tolerance)) ++off;
  return off;
}

TEST(GuidedUpsampling, PutsADepthEdgeInsideAMatchedPixelOnTheImagesEdge) {
  // A bright near object left of column 41 (odd: the edge splits the half-size pixel 20), a dark far
  // background right of it.
  constexpr int kEdge = 41;
  cv::Mat grey(40, 96, CV_8UC1, cv::Scalar(60)), truth(40, 96, CV_32FC1, cv::Scalar(8.0));
  grey.colRange(0, kEdge).setTo(200);
  truth.colRange(0, kEdge).setTo(20.0);
  const cv::Mat small = half_size_truth(truth), small_grey = half_size_view(grey);
  const cv::Mat nearest = upsample(small, small_grey, grey, false);
  const cv::Mat guided = upsample(small, small_grey, grey, true);
  EXPECT_EQ(pixels_off(nearest, truth, 0.01), truth.rows);  // column 40 (in half-size pixel 20) takes 8
  EXPECT_EQ(pixels_off(guided, truth, 0.01), 0);
}

TEST(GuidedUpsampling, ASlantedPlaneComesOutWithoutSteps) {
  // Flat grey (nothing to follow but distance); disparity 10 + 0.3 x + 0.1 y, full-size px.
  cv::Mat grey(48, 96, CV_8UC1, cv::Scalar(128)), truth(48, 96, CV_32FC1);
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) truth.at<float>(y, x) = static_cast<float>(10 + 0.3 * x + 0.1 * y);
  cv::Mat small(24, 48, CV_32FC1);
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x)  // the plane at the half-size pixel's centre, (2x + 0.5, 2y + 0.5)
      small.at<float>(y, x) = static_cast<float>((10 + 0.3 * (2 * x + 0.5) + 0.1 * (2 * y + 0.5)) / 2);
  const cv::Mat nearest = upsample(small, half_size_view(grey), grey, false);
  const cv::Mat guided = upsample(small, half_size_view(grey), grey, true);
  const cv::Rect inner(4, 4, 88, 40);  // away from the border, where the taps are one-sided
  const double nearest_error = cv::mean(cv::abs(nearest(inner) - truth(inner)))[0];
  const double guided_error = cv::mean(cv::abs(guided(inner) - truth(inner)))[0];
  // Each full-size pixel is half a pixel from its sample in x and in y: |±0.15 ± 0.05| on average.
  EXPECT_NEAR(nearest_error, 0.15, 0.01);
  EXPECT_LT(guided_error, 0.06);
}

TEST(GuidedUpsampling, TakesOnlyEstimatesAndLeavesNaNWhereThereAreNone) {
  cv::Mat grey(40, 80, CV_8UC1, cv::Scalar(100));
  cv::Mat small(20, 40, CV_32FC1, cv::Scalar(6.0));
  small.colRange(0, 20).setTo(kNaN);
  const cv::Mat out = upsample(small, half_size_view(grey), grey, true);
  for (int y = 0; y < out.rows; ++y) {
    for (int x = 0; x < out.cols; ++x) {
      const float d = out.at<float>(y, x);
      if (x < 40) {
        EXPECT_TRUE(std::isnan(d)) << x;  // the holes nearest neighbour keeps, no more, no less
      } else {
        EXPECT_FLOAT_EQ(d, 12.0f) << x;  // only the estimates, never a NaN in the average
      }
    }
  }
  small.setTo(kNaN);
  const cv::Mat none = upsample(small, half_size_view(grey), grey, true);
  EXPECT_EQ(cv::countNonZero(none == none), 0);  // NaN only
}

TEST(GuidedUpsampling, CarriesTheConfidenceAlongAndNamesWhatIsWrong) {
  cv::Mat grey(20, 40, CV_8UC1, cv::Scalar(100)), small_grey(10, 20, CV_8UC1, cv::Scalar(100));
  cv::Mat small(10, 20, CV_32FC1, cv::Scalar(3.0)), confidence(10, 20, CV_32FC1, cv::Scalar(0.25));
  const GuidedUpsampling up = guided_upsample(small, confidence, small_grey, grey);
  ASSERT_EQ(up.confidence.size(), grey.size());
  EXPECT_NEAR(cv::mean(up.confidence)[0], 0.25, 1e-6);
  EXPECT_TRUE(guided_upsample(small, cv::Mat(), small_grey, grey).confidence.empty());
  const auto message = [&](const cv::Mat& d, const cv::Mat& c, const cv::Mat& gs, const cv::Mat& g) {
    try {
      guided_upsample(d, c, gs, g);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(cv::Mat(10, 20, CV_8UC1), cv::Mat(), small_grey, grey).find("disparity"), std::string::npos);
  EXPECT_NE(message(small, cv::Mat(5, 5, CV_32FC1), small_grey, grey).find("confidence"), std::string::npos);
  EXPECT_NE(message(small, cv::Mat(), grey, grey).find("guide_small"), std::string::npos);
  EXPECT_NE(message(small, cv::Mat(), small_grey, cv::Mat(5, 5, CV_8UC1)).find("guide must"), std::string::npos);
}

// A random scene with what the vectorised pass must get right: textured guides, depth edges, slanted and
// noisy surfaces, holes (single pixels and blocks), a width that is no multiple of 16 and scales other than 2.
struct RandomScene {
  cv::Mat disparity, confidence, guide_small, guide;
};

RandomScene random_scene(cv::Size small_size, cv::Size size, uint64_t seed) {
  cv::RNG rng(seed);
  RandomScene s;
  s.guide.create(size, CV_8UC1);
  rng.fill(s.guide, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(s.guide, s.guide, cv::Size(5, 5), 1.5);
  cv::resize(s.guide, s.guide_small, small_size, 0, 0, cv::INTER_AREA);
  s.disparity.create(small_size, CV_32FC1);
  s.confidence.create(small_size, CV_32FC1);
  for (int y = 0; y < small_size.height; ++y) {
    for (int x = 0; x < small_size.width; ++x) {
      const bool near = s.guide_small.at<uint8_t>(y, x) > 128;  // edges that follow the image's
      s.disparity.at<float>(y, x) = (near ? 30.0f : 8.0f) + 0.05f * x + static_cast<float>(rng.gaussian(0.3));
      s.confidence.at<float>(y, x) = static_cast<float>(rng.uniform(0.0, 1.0));
    }
  }
  for (int k = 0; k < small_size.area() / 50; ++k) {
    s.disparity.at<float>(rng.uniform(0, small_size.height), rng.uniform(0, small_size.width)) = kNaN;
  }
  s.disparity(cv::Rect(0, 0, 7, 5)).setTo(kNaN);  // a hole block in the corner: clamped taps meet holes
  return s;
}

// Equal to the bit, NaN where the other is NaN.
int pixels_differing(const cv::Mat& a, const cv::Mat& b) {
  int differing = 0;
  for (int y = 0; y < a.rows; ++y) {
    for (int x = 0; x < a.cols; ++x) {
      const float u = a.at<float>(y, x), v = b.at<float>(y, x);
      if (!(u == v || (std::isnan(u) && std::isnan(v)))) ++differing;
    }
  }
  return differing;
}

TEST(GuidedUpsampling, VectorisedPassEqualsThePortableLoopToTheBit) {
  if (!cpu_has_avx512f()) GTEST_SKIP() << "this CPU has no AVX-512F: only the portable loop runs";
  const struct {
    cv::Size small, size;
  } cases[] = {{{160, 120}, {320, 240}}, {{101, 67}, {203, 134}}, {{90, 60}, {270, 181}}, {{64, 48}, {64, 48}}};
  GuidedUpsamplingOptions vectorised, portable;
  portable.vectorised = false;
  for (int radius = 1; radius <= 3; ++radius) {
    vectorised.radius = portable.radius = radius;
    for (const auto& c : cases) {
      const RandomScene s = random_scene(c.small, c.size, 17 + radius);
      const GuidedUpsampling fast = guided_upsample(s.disparity, s.confidence, s.guide_small, s.guide, vectorised);
      const GuidedUpsampling slow = guided_upsample(s.disparity, s.confidence, s.guide_small, s.guide, portable);
      EXPECT_EQ(pixels_differing(fast.disparity, slow.disparity), 0) << c.size << " radius " << radius;
      EXPECT_EQ(pixels_differing(fast.confidence, slow.confidence), 0) << c.size << " radius " << radius;
      const cv::Mat fast_only = guided_upsample(s.disparity, cv::Mat(), s.guide_small, s.guide, vectorised).disparity;
      EXPECT_EQ(pixels_differing(fast_only, slow.disparity), 0) << c.size << " radius " << radius;
      EXPECT_GT(cv::countNonZero(slow.disparity == slow.disparity), c.size.area() / 2);  // mostly estimates
    }
  }
}

// A 40 x 20 matched frame of a 80 x 40 input, the disparity 5 matched px everywhere.
StageFrame half_scale_frame(const cv::Mat& small_left, const cv::Mat& small_right, const cv::Mat& input) {
  StageFrame frame;
  frame.disparity = cv::Mat(20, 40, CV_32FC1, cv::Scalar(5.0));
  frame.grey_left = small_left;
  frame.grey_right = small_right;
  frame.input_left = frame.input_right = input;
  frame.max_disparity = 16;
  return frame;
}

// The stages that need textured views (the band refinement, the fusion) off.
MatchOptions without_band_and_fusion() {
  MatchOptions options;
  options.refinement_radius = 0;
  options.sgbm_fusion = false;
  return options;
}

// Stands in for the learned refinement: records the size it ran at.
class SizeRecorder : public DisparityStage {
 public:
  std::string name() const override { return kLearnedRefinementStage; }
  bool enabled(const MatchOptions&) const override { return true; }
  void apply(StageFrame& frame, const MatchOptions&) override {
    seen = frame.disparity.size();
    grey_seen = frame.grey_left.size();
    right_seen = frame.grey_right.size();
  }
  cv::Size seen, grey_seen, right_seen;
};

TEST(StagePlacement, RefineAtInputSizeRunsTheStagesAfterTheFusionOnTheInputsGrid) {
  cv::Mat grey(40, 80, CV_8UC1, cv::Scalar(100));
  for (const bool at_input : {false, true}) {
    auto recorder = std::make_shared<SizeRecorder>();
    StageFrame frame = half_scale_frame(half_size_view(grey), half_size_view(grey), grey);
    MatchOptions options = without_band_and_fusion();
    options.refine_at_input_size = at_input;
    std::map<std::string, double> stage_ms;
    run_stages(standard_stages(recorder), frame, options, &stage_ms);
    const cv::Size expected = at_input ? grey.size() : cv::Size(40, 20);
    EXPECT_EQ(recorder->seen, expected) << at_input;
    EXPECT_EQ(recorder->grey_seen, expected) << at_input;
    EXPECT_EQ(recorder->right_seen, expected) << at_input;  // both views, as the learned refinement needs
    EXPECT_EQ(frame.disparity.size(), grey.size());  // the output at the input's size either way
    EXPECT_FLOAT_EQ(frame.disparity.at<float>(10, 30), 10.0f);  // scaled once, not twice
    EXPECT_EQ(frame.max_disparity, 32);
    EXPECT_EQ(stage_ms.count(kUpsamplingStage), 1u);
  }
}

// Stands in for the fusion's SGBM: puts a known SGBM field into the frame where the learned refinement runs.
class SgbmSetter : public DisparityStage {
 public:
  explicit SgbmSetter(cv::Mat sgbm) : sgbm_(std::move(sgbm)) {}
  std::string name() const override { return kLearnedRefinementStage; }
  bool enabled(const MatchOptions&) const override { return true; }
  void apply(StageFrame& frame, const MatchOptions&) override { frame.sgbm = sgbm_.clone(); }

 private:
  cv::Mat sgbm_;
};

// At half scale the 4 input px of agreement are 2 matched px: SGBM 1.9 px off is averaged in, 2.1 px off is
// not, and the result is then scaled to input px once. The matched views are shifted by 7 px, so SGBM's
// values (both round to 7) match clearly better than the estimate's 5 and the census gate lets them in.
TEST(StagePlacement, SgbmAveragingRunsAfterTheLearnedRefinementWithItsLimitInInputPx) {
  cv::Mat small_left, small_right;
  test::make_shifted_pair(40, 20, 7, CV_8UC1, small_left, small_right);
  cv::Mat grey(40, 80, CV_8UC1, cv::Scalar(100));
  cv::Mat sgbm(20, 40, CV_32FC1, cv::Scalar(5.0f + 2.1f));
  sgbm(cv::Rect(0, 0, 20, 20)).setTo(5.0f + 1.9f);
  sgbm.at<float>(10, 14) = std::numeric_limits<float>::quiet_NaN();  // a hole among the averaged
  for (const bool averaging : {true, false}) {
    StageFrame frame = half_scale_frame(small_left, small_right, grey);
    MatchOptions options = without_band_and_fusion();
    options.guided_upsampling = false;
    options.sgbm_averaging = averaging;
    std::map<std::string, double> stage_ms;
    run_stages(standard_stages(std::make_shared<SgbmSetter>(sgbm)), frame, options, &stage_ms);
    EXPECT_NEAR(frame.disparity.at<float>(20, 30), averaging ? 2 * (5.0 + 1.9 / 2) : 10.0, 1e-5) << averaging;
    EXPECT_FLOAT_EQ(frame.disparity.at<float>(20, 70), 10.0f) << averaging;  // 2.1 matched px apart: kept
    EXPECT_FLOAT_EQ(frame.disparity.at<float>(21, 29), 10.0f) << averaging;  // SGBM's hole: kept
    EXPECT_EQ(stage_ms.count(kSgbmAveragingStage), averaging ? 1u : 0u);
  }
}

}  // namespace
}  // namespace mlg_stereo
