// Accuracy regression of the shipped default model on a real pair every machine can get: the Middlebury
// 2006 Aloe pair of Debian's opencv-doc, at half size (641x555, ground truth up to 106 px) and at full size
// (1282x1110, up to 211 px), with the command line's defaults (the range the scene publishes at that size,
// scale auto, 32 iterations, band refinement, SGBM fusion and learned refinement on, precision auto), scored
// on the pixels SGBM answers at the same range and on every ground-truth pixel.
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
// Measured with the shipped model, band refinement, fusion and the learned refinement that reads the fusion's
// SGBM (this test's output; "where SGBM answers" is the sgbm backend's default preset, stereo_image_proc's:
// SGBM 4.80 and 36.23); the limits leave 1.5 points of margin. The refinement before (no SGBM input) scored
// 3.96 and 14.07; without the learned refinement the same network scored 3.95 and 13.96, without the fusion
// 5.77 and 15.18, without band refinement and fusion 14.13 where SGBM answers and 23.52 overall: losing the
// band refinement fails here, and so does losing the fusion where SGBM answers.
constexpr double kMeasuredBad2WhereSgbmAnswers = 3.53, kMaxBad2WhereSgbmAnswers = kMeasuredBad2WhereSgbmAnswers + 1.5;
constexpr double kMeasuredBad2All = 13.38, kMaxBad2All = kMeasuredBad2All + 1.5;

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

struct AloePair {
  cv::Mat left, right, truth;  // truth CV_32FC1 px, 0 unknown
  int range = 0;               // as the scene publishes it at this size
};

// The pair at full size (1282x1110, range 256) or half size (641x555, range 128); empty when opencv-doc is
// absent.
AloePair aloe(bool half_size) {
  const std::string dir = kAloe;
  AloePair p;
  if (!std::filesystem::exists(dir + "/aloeGT.png")) return p;
  p.left = cv::imread(dir + "/aloeL.jpg"), p.right = cv::imread(dir + "/aloeR.jpg");
  const cv::Mat gt = cv::imread(dir + "/aloeGT.png", cv::IMREAD_GRAYSCALE);
  p.range = half_size ? 128 : 256;
  if (!half_size) {
    gt.convertTo(p.truth, CV_32F);
    return p;
  }
  p.left = half(p.left), p.right = half(p.right);
  cv::resize(gt, p.truth, p.left.size(), 0, 0, cv::INTER_NEAREST);
  p.truth.convertTo(p.truth, CV_32F, 0.5);  // half-size disparities; 0 stays unknown
  return p;
}

cv::Mat match(const std::string& backend, const AloePair& p, bool learned_refinement = true) {
  MatcherSpec spec;
  spec.backend = backend;
  spec.num_threads = 2;
  MatchOptions options;
  options.max_disparity = p.range;
  options.learned_refinement = learned_refinement;
  return match_input_range(*create_matcher(spec), p.left, p.right, options, kAutomaticScale).result.disparity;
}

#define SKIP_WITHOUT_ALOE_OR_MODEL(pair)                                                                         \
  if ((pair).left.empty()) GTEST_SKIP() << kAloe << "/aloeGT.png is absent: apt-get install opencv-doc (scripts/install_deps.sh does)"; \
  if (find_default_model().empty()) GTEST_SKIP() << "the shipped model is not installed beside this build"

TEST(AloeAccuracy, DefaultModelIsPreciseWhereSgbmAnswersAndDenseElsewhere) {
  const AloePair pair = aloe(true);
  SKIP_WITHOUT_ALOE_OR_MODEL(pair);
  const cv::Mat sgbm = match("sgbm", pair), mlg = match("mlg", pair);
  const Bad2 net = bad_2(mlg, pair.truth, sgbm), reference = bad_2(sgbm, pair.truth, sgbm);
  RecordProperty("mlg_bad2_all", std::to_string(net.all));
  RecordProperty("mlg_bad2_sgbm_answers", std::to_string(net.sgbm_answers));
  std::cout << "Aloe half size, bad-2 %: mlg " << net.all << " (where SGBM answers " << net.sgbm_answers << "), SGBM "
            << reference.all << " (where it answers " << reference.sgbm_answers << ")\n";
  EXPECT_LT(net.sgbm_answers, kMaxBad2WhereSgbmAnswers) << "measured " << kMeasuredBad2WhereSgbmAnswers;
  EXPECT_LT(net.all, kMaxBad2All) << "measured " << kMeasuredBad2All;
  EXPECT_LT(net.all, 0.6 * reference.all) << "dense: well below SGBM with its holes counted";
  EXPECT_LE(net.sgbm_answers, reference.sgbm_answers) << "as precise as SGBM where SGBM answers";
}

// At full size the learned full-resolution refinement is what pays most where SGBM answers (this test's
// output, the same mask as above: 3.15 with it, 3.89 without; before it read SGBM, 3.65): losing it fails here.
constexpr double kMeasuredFullSizeWhereSgbmAnswers = 3.15, kMeasuredFullSizeWithoutLearned = 3.89;

TEST(AloeAccuracy, LearnedRefinementMakesTheFullSizePairPreciseWhereSgbmAnswers) {
  const AloePair pair = aloe(false);
  SKIP_WITHOUT_ALOE_OR_MODEL(pair);
  const cv::Mat sgbm = match("sgbm", pair);
  const Bad2 with = bad_2(match("mlg", pair), pair.truth, sgbm);
  const Bad2 without = bad_2(match("mlg", pair, false), pair.truth, sgbm);
  std::cout << "Aloe full size, bad-2 % where SGBM answers: " << with.sgbm_answers << " with the learned refinement, "
            << without.sgbm_answers << " without; overall " << with.all << " and " << without.all << "\n";
  EXPECT_LT(with.sgbm_answers, kMeasuredFullSizeWhereSgbmAnswers + 0.25);
  EXPECT_LT(with.sgbm_answers, without.sgbm_answers - 0.2) << "measured " << kMeasuredFullSizeWhereSgbmAnswers
                                                           << " against " << kMeasuredFullSizeWithoutLearned;
  EXPECT_LE(with.all, without.all);
}

}  // namespace
}  // namespace mlg_stereo
