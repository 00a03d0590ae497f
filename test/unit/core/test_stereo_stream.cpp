// The stream state between frames (matchers/stereo_stream.hpp): when a frame starts warm, what it starts
// from, and every reason to start cold; the scaling of a warm start in match_at_scale.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "mlg_stereo/matchers/scaled_matching.hpp"
#include "mlg_stereo/matchers/stereo_stream.hpp"

using namespace mlg_stereo;

namespace {

// An iterative backend that records what it was given and answers 10 + the frame count (px), so that each
// result can be told from the last.
class RecordingMatcher : public StereoMatcher {
 public:
  explicit RecordingMatcher(bool warm_capable = true) : warm_capable_(warm_capable) {}
  std::string name() const override { return "recording"; }
  MatchResult match(const cv::Mat& left, const cv::Mat&, const MatchOptions& options) override {
    if (fail_next) {
      fail_next = false;
      throw std::runtime_error("injected failure");
    }
    last_initial = options.initial_disparity.clone();
    last_convergence = options.convergence_px;
    MatchResult r;
    r.disparity = cv::Mat(left.size(), CV_32FC1, cv::Scalar(10.0 + calls++));
    r.iterations_used = 1;
    r.warm_started = warm_capable_ && !options.initial_disparity.empty();
    return r;
  }
  cv::Mat last_initial;
  double last_convergence = -1;
  int calls = 0;
  bool fail_next = false;

 private:
  bool warm_capable_;
};

cv::Mat textured(int width, int height, int seed) {
  cv::Mat m(height, width, CV_8UC1);
  cv::RNG rng(static_cast<uint64_t>(seed));
  rng.fill(m, cv::RNG::UNIFORM, 60, 200);
  return m;
}

double value_of(const cv::Mat& m) { return m.empty() ? std::nan("") : m.at<float>(0, 0); }

}  // namespace

TEST(StereoStream, ContinuousFramesStartFromThePreviousResult) {
  RecordingMatcher matcher;
  StereoStream stream;
  const auto left = textured(64, 48, 1), right = textured(64, 48, 2);
  MatchOptions o;
  auto first = stream.match(matcher, left, right, 0.0, "cam", o, 1.0);
  EXPECT_FALSE(first.warm);
  EXPECT_EQ(first.cold_reason, "first frame");
  EXPECT_TRUE(matcher.last_initial.empty());
  auto second = stream.match(matcher, left, right, 0.1, "cam", o, 1.0);
  EXPECT_TRUE(second.warm) << second.cold_reason;
  EXPECT_EQ(value_of(matcher.last_initial), 10.0);  // the first frame's result
  stream.match(matcher, left, right, 0.2, "cam", o, 1.0);
  EXPECT_EQ(value_of(matcher.last_initial), 11.0);
  EXPECT_DOUBLE_EQ(matcher.last_convergence, StreamOptions().convergence_px);
}

TEST(StereoStream, EveryDiscontinuityStartsCold) {
  RecordingMatcher matcher;
  StereoStream stream;
  const auto left = textured(64, 48, 1), right = textured(64, 48, 2);
  MatchOptions o;
  double t = 0;
  auto step = [&](const cv::Mat& l, double stamp, const std::string& calib, const MatchOptions& opt, double scale) {
    t = stamp;
    return stream.match(matcher, l, right.size() == l.size() ? right : textured(l.cols, l.rows, 2), stamp, calib, opt,
                        scale);
  };
  step(left, 0.0, "cam", o, 1.0);
  EXPECT_TRUE(step(left, 0.1, "cam", o, 1.0).warm);
  auto gap = step(left, 0.9, "cam", o, 1.0);
  EXPECT_FALSE(gap.warm);
  EXPECT_NE(gap.cold_reason.find("stamp gap"), std::string::npos) << gap.cold_reason;
  EXPECT_TRUE(step(left, 1.0, "cam", o, 1.0).warm);
  EXPECT_NE(step(left, 0.5, "cam", o, 1.0).cold_reason.find("stamp went back"), std::string::npos);
  step(left, 0.6, "cam", o, 1.0);
  EXPECT_EQ(step(textured(80, 48, 1), 0.7, "cam", o, 1.0).cold_reason, "size");
  step(left, 0.8, "cam", o, 1.0);
  step(left, 0.9, "cam", o, 1.0);
  EXPECT_EQ(step(left, 1.0, "cam2", o, 1.0).cold_reason, "calibration");
  MatchOptions wider = o;
  wider.max_disparity = o.max_disparity + 32;
  EXPECT_EQ(step(left, 1.1, "cam2", wider, 1.0).cold_reason, "settings");
  EXPECT_EQ(step(left, 1.2, "cam2", wider, 0.5).cold_reason, "settings");  // another scale
  EXPECT_TRUE(step(left, 1.3, "cam2", wider, 0.5).warm);
  // A cut: the left view inverted is far beyond the photometric threshold; noise of a few levels is not.
  auto cut = step(255 - left, 1.4, "cam2", wider, 0.5);
  EXPECT_NE(cut.cold_reason.find("photometric change"), std::string::npos) << cut.cold_reason;
  EXPECT_GT(cut.photometric_change, 25.0);
  cv::Mat noisy = 255 - left + textured(64, 48, 9) / 40;
  auto small = step(noisy, 1.5, "cam2", wider, 0.5);
  EXPECT_TRUE(small.warm) << small.cold_reason;
  EXPECT_LT(small.photometric_change, 10.0);
  stream.reset("reconfigure");
  EXPECT_EQ(step(noisy, 1.6, "cam2", wider, 0.5).cold_reason, "reconfigure");
  // A frame that throws leaves nothing to start from.
  matcher.fail_next = true;
  EXPECT_THROW(step(noisy, 1.7, "cam2", wider, 0.5), std::runtime_error);
  EXPECT_FALSE(step(noisy, 1.8, "cam2", wider, 0.5).warm);
}

TEST(StereoStream, WarmStartOffAndBackendsWithoutOneStayCold) {
  const auto left = textured(64, 48, 1), right = textured(64, 48, 2);
  MatchOptions o;
  RecordingMatcher matcher;
  StreamOptions off;
  off.warm_start = false;
  StereoStream cold(off);
  cold.match(matcher, left, right, 0.0, "", o, 1.0);
  auto second = cold.match(matcher, left, right, 0.1, "", o, 1.0);
  EXPECT_FALSE(second.warm);
  EXPECT_EQ(second.cold_reason, "warm start off");
  EXPECT_TRUE(matcher.last_initial.empty());
  RecordingMatcher classic(false);
  StereoStream stream;
  stream.match(classic, left, right, 0.0, "", o, 1.0);
  EXPECT_EQ(stream.match(classic, left, right, 0.1, "", o, 1.0).cold_reason, "backend has no warm start");
  StreamOptions bad;
  bad.max_gap_s = 0;
  EXPECT_THROW(StereoStream{bad}, std::invalid_argument);
}

TEST(StereoStream, MatchAtScaleBringsTheStartToMatchedPixels) {
  RecordingMatcher matcher;
  const auto left = textured(64, 48, 1), right = textured(64, 48, 2);
  MatchOptions o;
  o.initial_disparity = cv::Mat(48, 64, CV_32FC1, cv::Scalar(20.0));
  o.initial_disparity.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  o.convergence_px = 0.4;
  match_at_scale(matcher, left, right, o, 0.5);
  ASSERT_EQ(matcher.last_initial.size(), cv::Size(32, 24));
  EXPECT_TRUE(std::isnan(matcher.last_initial.at<float>(0, 0)));  // holes stay holes
  EXPECT_FLOAT_EQ(matcher.last_initial.at<float>(10, 10), 10.0f);  // input px -> matched px
  EXPECT_DOUBLE_EQ(matcher.last_convergence, 0.2);
}
