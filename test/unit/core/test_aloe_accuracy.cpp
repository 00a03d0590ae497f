// Accuracy regression of the shipped default model on a real pair every machine can get: the Middlebury
// 2006 Aloe pair of Debian's opencv-doc, at half size (641x555, ground truth up to 106 px) with the
// command line's defaults (range 128 as the scene publishes it at this size, scale auto, 32 iterations,
// refinement and SGBM fusion on, precision auto), scored on the pixels SGBM answers at the same range and on
// every ground-truth pixel.
// The thresholds come from the measured figures (docs/training.md) with a margin for libtorch versions and
// CPUs; a model or refinement that loses its precision fails here.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mlg_stereo/matchers/scaled_matching.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"

namespace mlg_stereo {
namespace {

const char* const kAloe = "/usr/share/doc/opencv-doc/examples/data";
// Measured with the shipped model, refinement and fusion (README, test set: Aloe half size; SGBM 4.80 and
// 36.23); the limits leave 1.5 points of margin. Without the fusion the same model scores 5.77 and 15.18,
// without refinement and fusion 14.13 where SGBM answers and 23.52 overall: losing the refinement fails here,
// and so does losing the fusion where SGBM answers.
constexpr double kMeasuredBad2WhereSgbmAnswers = 3.95, kMaxBad2WhereSgbmAnswers = kMeasuredBad2WhereSgbmAnswers + 1.5;
constexpr double kMeasuredBad2All = 13.96, kMaxBad2All = kMeasuredBad2All + 1.5;

struct Bad2 {
  double all = 0;           // % of ground-truth pixels off by > 2 px or without an estimate
  double sgbm_answers = 0;  // the same over the pixels SGBM answers
};

Bad2 bad_2(const cv::Mat& disparity, const cv::Mat& truth, const cv::Mat& sgbm) {
  int64_t n = 0, bad = 0, n_answered = 0, bad_answered = 0;
  for (int y = 0; y < truth.rows; ++y) {
    for (int x = 0; x < truth.cols; ++x) {
      const float g = truth.at<float>(y, x), d = disparity.at<float>(y, x);
      if (!(g > 0)) continue;
      const bool wrong = !std::isfinite(d) || std::abs(d - g) > 2.0f;
      ++n, bad += wrong;
      if (std::isfinite(sgbm.at<float>(y, x))) ++n_answered, bad_answered += wrong;
    }
  }
  return {100.0 * bad / n, 100.0 * bad_answered / n_answered};
}

cv::Mat half(const cv::Mat& image) {
  cv::Mat out;
  cv::resize(image, out, cv::Size(image.cols / 2, image.rows / 2), 0, 0, cv::INTER_AREA);
  return out;
}

TEST(AloeAccuracy, DefaultModelIsPreciseWhereSgbmAnswersAndDenseElsewhere) {
  const std::string dir = kAloe;
  if (!std::filesystem::exists(dir + "/aloeGT.png")) {
    GTEST_SKIP() << dir << "/aloeGT.png is absent: apt-get install opencv-doc (scripts/install_deps.sh does)";
  }
  if (find_default_model().empty()) GTEST_SKIP() << "the shipped model is not installed beside this build";
  const cv::Mat left = half(cv::imread(dir + "/aloeL.jpg")), right = half(cv::imread(dir + "/aloeR.jpg"));
  cv::Mat truth;
  cv::resize(cv::imread(dir + "/aloeGT.png", cv::IMREAD_GRAYSCALE), truth, left.size(), 0, 0, cv::INTER_NEAREST);
  truth.convertTo(truth, CV_32F, 0.5);  // half-size disparities; 0 stays unknown
  MatchOptions options;
  options.max_disparity = 128;
  MatcherSpec sgbm_spec;
  sgbm_spec.backend = "sgbm";
  const cv::Mat sgbm = match_input_range(*create_matcher(sgbm_spec), left, right, options, kAutomaticScale).result.disparity;
  MatcherSpec spec;
  spec.num_threads = 2;
  const cv::Mat mlg = match_input_range(*create_matcher(spec), left, right, options, kAutomaticScale).result.disparity;
  const Bad2 net = bad_2(mlg, truth, sgbm), reference = bad_2(sgbm, truth, sgbm);
  RecordProperty("mlg_bad2_all", std::to_string(net.all));
  RecordProperty("mlg_bad2_sgbm_answers", std::to_string(net.sgbm_answers));
  std::cout << "Aloe half size, bad-2 %: mlg " << net.all << " (where SGBM answers " << net.sgbm_answers << "), SGBM "
            << reference.all << " (where it answers " << reference.sgbm_answers << ")\n";
  EXPECT_LT(net.sgbm_answers, kMaxBad2WhereSgbmAnswers) << "measured " << kMeasuredBad2WhereSgbmAnswers;
  EXPECT_LT(net.all, kMaxBad2All) << "measured " << kMeasuredBad2All;
  EXPECT_LT(net.all, 0.6 * reference.all) << "dense: well below SGBM with its holes counted";
  EXPECT_LE(net.sgbm_answers, reference.sgbm_answers) << "as precise as SGBM where SGBM answers";
}

}  // namespace
}  // namespace mlg_stereo
