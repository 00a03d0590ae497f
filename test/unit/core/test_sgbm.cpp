// SGBM with stereo_image_proc defaults and OpenCV's recommended preset on a synthetic pair and on Middlebury
// 2001 tsukuba; the factory.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/matchers/scaled_matching.hpp"
#include "mlg_stereo/matchers/sgbm_matcher.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "synthetic_pairs.hpp"

namespace mlg_stereo {
namespace {

MatcherSpec sgbm_spec(const std::string& preset = kDefaultSgbmPreset) {
  MatcherSpec spec;
  spec.backend = "sgbm";
  spec.sgbm_preset = preset;
  return spec;
}

// Share of ground-truth pixels of tsukuba (disparity = value / 16) more than 2 px off, no estimate counting as
// off; *missing: the share without an estimate. -1 without ../shared.
double tsukuba_bad_2(const std::string& preset, double* missing_share = nullptr) {
  const std::string dir = test::shared_data("middlebury2001/tsukuba/");
  if (!std::filesystem::exists(dir + "im2.png")) return -1;
  const cv::Mat left = read_image(dir + "im2.png");
  const cv::Mat right = read_image(dir + "im6.png");
  const cv::Mat gt = read_image(dir + "disp2.png", cv::IMREAD_GRAYSCALE);
  MatchOptions options;
  options.max_disparity = 16;  // tsukuba's disparities lie in 0..15
  const MatchResult r = create_matcher(sgbm_spec(preset))->match(left, right, options);
  int total = 0, bad = 0, missing = 0;
  for (int y = 0; y < gt.rows; ++y) {
    for (int x = 0; x < gt.cols; ++x) {
      if (gt.at<uchar>(y, x) == 0) continue;
      ++total;
      const float d = r.disparity.at<float>(y, x);
      missing += std::isnan(d);
      bad += std::isnan(d) || std::abs(d - gt.at<uchar>(y, x) / 16.f) > 2.f;
    }
  }
  if (missing_share) *missing_share = total ? static_cast<double>(missing) / total : 0.0;
  return total ? static_cast<double>(bad) / total : 1.0;
}

TEST(Sgbm, RecoversConstantShift) {
  cv::Mat left, right;
  test::make_shifted_pair(320, 240, 9, CV_8UC1, left, right);
  MatchOptions options;
  options.max_disparity = 20;  // rounded up to 32
  const MatchResult r = create_matcher(sgbm_spec())->match(left, right, options);
  ASSERT_EQ(r.disparity.type(), CV_32FC1);
  ASSERT_EQ(r.disparity.size(), left.size());
  EXPECT_EQ(r.max_disparity_used, 32);
  int valid = 0, good = 0;
  for (int y = 0; y < r.disparity.rows; ++y) {
    for (int x = 0; x < r.disparity.cols; ++x) {
      const float d = r.disparity.at<float>(y, x);
      if (std::isnan(d)) continue;
      ++valid;
      good += std::abs(d - 9.f) <= 0.5f;
    }
  }
  EXPECT_GT(valid, 0.7 * left.total()) << "valid pixels";
  EXPECT_GT(good, 0.95 * valid) << "pixels within 0.5 px of 9";
  // Columns left of the search range have no match: NaN, never a number below min_disparity.
  EXPECT_TRUE(std::isnan(r.disparity.at<float>(120, 0)));
}

TEST(ScaledMatching, HalfScaleGivesInputSizeAndInputPixels) {
  cv::Mat left, right;
  test::make_shifted_pair(320, 240, 18, CV_8UC1, left, right);  // 18 px here, 9 px at half size
  MatchOptions options;
  options.max_disparity = 32;  // matched pixels: 64 input pixels
  const ScaledMatch m = match_at_scale(*create_matcher(sgbm_spec()), left, right, options, 0.5);
  ASSERT_EQ(m.result.disparity.size(), left.size());
  EXPECT_DOUBLE_EQ(m.scale_back, 2.0);
  EXPECT_DOUBLE_EQ(m.max_disparity_used, 64.0);
  int valid = 0, good = 0;
  for (int y = 0; y < left.rows; ++y) {
    for (int x = 0; x < left.cols; ++x) {
      const float d = m.result.disparity.at<float>(y, x);
      if (std::isnan(d)) continue;
      ++valid;
      good += std::abs(d - 18.f) <= 1.0f;
    }
  }
  EXPECT_GT(valid, 0.6 * left.total());
  EXPECT_GT(good, 0.9 * valid);
  EXPECT_EQ(matching_size(cv::Size(5, 3), 0.01), cv::Size(1, 1));  // never empty
  EXPECT_EQ(matching_size(cv::Size(64, 48), 2.0), cv::Size(64, 48));  // never enlarged
}

// A matcher that reports a trained range and records what it was asked for.
class RangeRecorder : public StereoMatcher {
 public:
  explicit RangeRecorder(int trained) : trained_(trained) {}
  std::string name() const override { return "recorder"; }
  int trained_max_disparity() const override { return trained_; }
  int minimum_side() const override { return 64; }
  MatchResult match(const cv::Mat& left, const cv::Mat&, const MatchOptions& options) override {
    asked = options.max_disparity;
    width = left.cols;
    MatchResult r;
    r.disparity = cv::Mat(left.size(), CV_32FC1, cv::Scalar(1.0f));
    r.max_disparity_used = options.max_disparity;
    return r;
  }
  int asked = 0, width = 0;

 private:
  int trained_;
};

TEST(ScaledMatching, AutomaticScaleFitsTheRequestedRangeIntoTheTrainedOne) {
  EXPECT_DOUBLE_EQ(automatic_scale(256, 160), 0.625);
  EXPECT_DOUBLE_EQ(automatic_scale(100, 160), 1.0);  // fits already: never enlarged
  EXPECT_DOUBLE_EQ(automatic_scale(256, 0), 1.0);    // no trained range (SGBM, older files)
  const cv::Mat image(200, 400, CV_8UC1, cv::Scalar(7));
  MatchOptions options;
  options.max_disparity = 256;  // input pixels
  RangeRecorder trained(128);
  const ScaledMatch a = match_input_range(trained, image, image, options, kAutomaticScale);
  EXPECT_TRUE(a.automatic);
  EXPECT_DOUBLE_EQ(a.scale, 0.5);
  EXPECT_EQ(trained.width, 200);
  EXPECT_EQ(trained.asked, 128);  // 256 input px at half width
  EXPECT_DOUBLE_EQ(a.max_disparity_used, 256.0);
  EXPECT_FLOAT_EQ(a.result.disparity.at<float>(0, 0), 2.0f);  // back in input pixels
  // An explicit scale wins over the trained range.
  const ScaledMatch b = match_input_range(trained, image, image, options, 1.0);
  EXPECT_FALSE(b.automatic);
  EXPECT_EQ(trained.width, 400);
  EXPECT_EQ(trained.asked, 256);
  // A range that does not divide evenly is rounded up, never down.
  options.max_disparity = 100;
  match_input_range(trained, image, image, options, 0.3);
  EXPECT_EQ(trained.width, 120);
  EXPECT_EQ(trained.asked, 30);
  options.max_disparity = 101;
  match_input_range(trained, image, image, options, 0.3);
  EXPECT_EQ(trained.asked, 31);
  // A small image: the automatic scale stops where the backend's minimum side (64 px) is reached.
  const cv::Mat small(80, 200, CV_8UC1, cv::Scalar(7));
  options.max_disparity = 1024;  // 128 / 1024 = 0.125 would give 25 x 10
  const ScaledMatch c = match_input_range(trained, small, small, options, kAutomaticScale);
  EXPECT_DOUBLE_EQ(c.scale, 0.8);
  EXPECT_EQ(trained.width, 160);
}

// Anytime refinement: a budget no frame can meet leaves the one guaranteed iteration, no budget runs all.
TEST(MlgMatcher, LatencyBudgetEndsTheRefinementEarly) {
  MatcherSpec spec;
  spec.backend = "mlg";
  spec.config = "tiny";  // random weights: only the iteration count matters here
  spec.num_threads = 2;
  const auto matcher = create_matcher(spec);
  cv::Mat left, right;
  test::make_shifted_pair(96, 64, 4, CV_8UC1, left, right);
  MatchOptions options;
  options.iterations = 5;
  options.max_disparity = 32;
  EXPECT_EQ(matcher->match(left, right, options).iterations_used, 5);
  options.time_budget_ms = 1e-3;
  EXPECT_EQ(matcher->match(left, right, options).iterations_used, 1);
  options.time_budget_ms = 1e7;
  EXPECT_EQ(matcher->match(left, right, options).iterations_used, 5);
}

TEST(Sgbm, AcceptsColourAndSixteenBitInputs) {
  cv::Mat left, right;
  test::make_shifted_pair(160, 120, 5, CV_8UC3, left, right);
  MatchOptions options;
  options.max_disparity = 16;
  auto matcher = create_matcher(sgbm_spec());
  EXPECT_EQ(matcher->match(left, right, options).disparity.size(), left.size());
  cv::Mat l16, r16;
  to_grey8(left).convertTo(l16, CV_16U, 257.0);
  to_grey8(right).convertTo(r16, CV_16U, 257.0);
  EXPECT_EQ(matcher->match(l16, r16, options).disparity.size(), left.size());
  EXPECT_THROW(matcher->match(left, right(cv::Rect(0, 0, 100, 100)), options), std::invalid_argument);
}

TEST(Sgbm, TsukubaBadTwoBelowTwentyPercent) {
  double missing = 0;
  const double bad2 = tsukuba_bad_2(kDefaultSgbmPreset, &missing);
  if (bad2 < 0) GTEST_SKIP() << "../shared absent: middlebury2001/tsukuba";
  std::cout << "tsukuba sgbm: bad-2 " << 100 * bad2 << "% (" << 100.0 * missing << "% without estimate)\n";
  EXPECT_LT(bad2, 0.20);
}

// OpenCV's recommended settings (block 5, P1 = 8 * 25, P2 = 32 * 25, 3-way): as precise on the synthetic shift,
// and on tsukuba a stronger baseline than stereo_image_proc's: fewer holes, fewer pixels off by 2 px or more.
TEST(Sgbm, OpenCvPresetIsTheStrongerBaseline) {
  const SgbmParameters p = sgbm_preset("opencv");
  EXPECT_EQ(p.block_size, 5);
  EXPECT_EQ(p.p1, 8 * 5 * 5);
  EXPECT_EQ(p.p2, 32 * 5 * 5);
  EXPECT_TRUE(p.three_way);
  EXPECT_EQ(p.uniqueness_ratio, 10);
  EXPECT_EQ(p.disp12_max_diff, 1);
  cv::Mat left, right;
  test::make_shifted_pair(320, 240, 9, CV_8UC1, left, right);
  MatchOptions options;
  options.max_disparity = 20;
  const MatchResult r = create_matcher(sgbm_spec("opencv"))->match(left, right, options);
  int valid = 0, good = 0;
  for (int y = 0; y < r.disparity.rows; ++y) {
    for (int x = 0; x < r.disparity.cols; ++x) {
      const float d = r.disparity.at<float>(y, x);
      if (std::isnan(d)) continue;
      ++valid;
      good += std::abs(d - 9.f) <= 0.5f;
    }
  }
  EXPECT_GT(valid, 0.7 * left.total());
  EXPECT_GT(good, 0.95 * valid);
  double missing_ros = 0, missing_opencv = 0;
  const double ros = tsukuba_bad_2(kDefaultSgbmPreset, &missing_ros);
  if (ros < 0) GTEST_SKIP() << "../shared absent: middlebury2001/tsukuba";
  const double opencv = tsukuba_bad_2("opencv", &missing_opencv);
  std::cout << "tsukuba bad-2: stereo_image_proc " << 100 * ros << "% (holes " << 100 * missing_ros << "%), opencv "
            << 100 * opencv << "% (holes " << 100 * missing_opencv << "%)\n";
  EXPECT_LT(opencv, ros);
  EXPECT_LT(missing_opencv, missing_ros);
}

TEST(MatcherFactory, UnknownBackendNamesValueAndAllowed) {
  MatcherSpec spec;
  spec.backend = "bm";
  try {
    create_matcher(spec);
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("'bm'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("mlg, sgbm, torchscript"), std::string::npos) << msg;
  }
}

TEST(MatcherFactory, SgbmIsCpuOnly) {
  MatcherSpec spec = sgbm_spec();
  spec.device = "cuda";
  EXPECT_THROW(create_matcher(spec), std::runtime_error);
  EXPECT_EQ(create_matcher(sgbm_spec())->name(), "sgbm");
  EXPECT_EQ(create_matcher(sgbm_spec("opencv"))->name(), "sgbm (opencv preset)");
}

// A range as wide as the image leaves no column with its whole range inside it: no estimate anywhere, in
// both presets (OpenCV's 3-way mode would abort the process there).
TEST(Sgbm, RangeAsWideAsTheImageAnswersNowhereInEveryPreset) {
  cv::Mat left, right;
  test::make_shifted_pair(256, 96, 9, CV_8UC1, left, right);
  for (const auto& preset : sgbm_preset_names()) {
    for (const int range : {256, 300}) {
      MatchOptions options;
      options.max_disparity = range;
      const MatchResult r = create_matcher(sgbm_spec(preset))->match(left, right, options);
      ASSERT_EQ(r.disparity.size(), left.size()) << preset;
      EXPECT_EQ(cv::countNonZero(r.disparity == r.disparity), 0) << preset << " " << range;  // all NaN
    }
    MatchOptions options;
    options.max_disparity = 224;  // narrower than the image: the shift is found in the columns right of it
    const MatchResult r = create_matcher(sgbm_spec(preset))->match(left, right, options);
    EXPECT_NEAR(r.disparity.at<float>(48, 250), 9.0f, 0.5f) << preset;
  }
}

// An unknown preset fails at creation, for every backend (they all may run SGBM), naming it and the presets.
TEST(MatcherFactory, UnknownSgbmPresetIsNamedWithTheKnownOnes) {
  for (const char* backend : {"sgbm", "mlg"}) {
    MatcherSpec spec = sgbm_spec();
    spec.backend = backend;
    spec.config = "tiny";
    (spec.backend == "sgbm" ? spec.sgbm_preset : spec.fusion_sgbm_preset) = "fastest";
    try {
      create_matcher(spec);
      FAIL() << backend;
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("'fastest'"), std::string::npos) << msg;
      EXPECT_NE(msg.find("stereo_image_proc | opencv"), std::string::npos) << msg;
    }
  }
}

}  // namespace
}  // namespace mlg_stereo
