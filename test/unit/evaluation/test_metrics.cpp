// Disparity metrics on hand-computed arrays: EPE, each bad-x threshold, KITTI D1 with its 5 % rule, holes,
// density, and the two ways of pooling pairs.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/evaluation/metrics.hpp"

namespace mlg_stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// 2x4 pair. Pixel 6 has unknown ground truth (not evaluated), pixel 7 has no prediction (a hole).
// Errors of the 6 predicted pixels: 0.2, 0.7, 1.5, 4 (gt 10: > 5 %), 4 (gt 100: < 5 %), 3 (not > 3).
torch::Tensor gt() { return torch::tensor({10.f, 10.f, 10.f, 10.f, 100.f, 100.f, kNaN, 10.f}).view({2, 4}); }
torch::Tensor prediction(float hole = kNaN) {
  return torch::tensor({10.2f, 10.7f, 11.5f, 14.f, 104.f, 103.f, 5.f, hole}).view({2, 4});
}
torch::Tensor all_valid() { return torch::ones({2, 4}); }

TEST(Metrics, HandComputedWithHolesAsErrors) {
  const auto m = compute_metrics(prediction(), gt(), all_valid(), true);
  EXPECT_EQ(m.evaluated_pixels, 7);
  EXPECT_NEAR(m.density, 6.0 / 7.0, 1e-12);
  EXPECT_NEAR(m.epe, 13.4 / 6.0, 1e-6);
  EXPECT_NEAR(m.bad_0_5, 100.0 * 6 / 7, 1e-9);
  EXPECT_NEAR(m.bad_1, 100.0 * 5 / 7, 1e-9);
  EXPECT_NEAR(m.bad_2, 100.0 * 4 / 7, 1e-9);
  EXPECT_NEAR(m.bad_3, 100.0 * 3 / 7, 1e-9);
  EXPECT_NEAR(m.d1, 100.0 * 2 / 7, 1e-9);  // the gt-10 pixel with error 4, and the hole
}

TEST(Metrics, HolesIgnoredWhenNotErrors) {
  const auto m = compute_metrics(prediction(), gt(), all_valid(), false);
  EXPECT_EQ(m.evaluated_pixels, 7);
  EXPECT_NEAR(m.density, 6.0 / 7.0, 1e-12);
  EXPECT_NEAR(m.epe, 13.4 / 6.0, 1e-6);
  EXPECT_NEAR(m.bad_0_5, 100.0 * 5 / 6, 1e-9);
  EXPECT_NEAR(m.bad_1, 100.0 * 4 / 6, 1e-9);
  EXPECT_NEAR(m.bad_2, 100.0 * 3 / 6, 1e-9);
  EXPECT_NEAR(m.bad_3, 100.0 * 2 / 6, 1e-9);
  EXPECT_NEAR(m.d1, 100.0 * 1 / 6, 1e-9);
}

TEST(Metrics, InfinitePredictionIsAHole) {
  const auto m = compute_metrics(prediction(kInf), gt(), all_valid(), true);
  EXPECT_NEAR(m.density, 6.0 / 7.0, 1e-12);
  EXPECT_NEAR(m.epe, 13.4 / 6.0, 1e-6);
  EXPECT_NEAR(m.bad_3, 100.0 * 3 / 7, 1e-9);
}

TEST(Metrics, ValidMaskExcludesPixels) {
  auto valid = all_valid();
  valid[0][0] = 0;  // drops the 0.2 px error
  const auto m = compute_metrics(prediction(), gt(), valid, true);
  EXPECT_EQ(m.evaluated_pixels, 6);
  EXPECT_NEAR(m.epe, 13.2 / 5.0, 1e-6);
  EXPECT_NEAR(m.bad_0_5, 100.0 * 6 / 6, 1e-9);
  EXPECT_NEAR(m.density, 5.0 / 6.0, 1e-12);
}

TEST(Metrics, PredictionMaskMakesHoles) {
  auto mask = torch::ones({2, 4}, torch::kBool);
  mask[1][1] = false;  // the pixel with error 3 becomes a hole
  const auto m = compute_metrics(prediction(), gt(), all_valid(), true, mask);
  EXPECT_NEAR(m.density, 5.0 / 7.0, 1e-12);
  EXPECT_NEAR(m.epe, 10.4 / 5.0, 1e-6);
  EXPECT_NEAR(m.bad_2, 100.0 * 4 / 7, 1e-9);  // 4, 4 and two holes
  EXPECT_NEAR(m.bad_3, 100.0 * 4 / 7, 1e-9);
}

TEST(Metrics, AcceptsBatchLayoutsAndRejectsMismatches) {
  const auto m = compute_metrics(prediction().view({1, 1, 2, 4}), gt().view({1, 2, 4}), all_valid(), true);
  EXPECT_NEAR(m.epe, 13.4 / 6.0, 1e-6);
  EXPECT_THROW(compute_metrics(prediction().view({4, 2}), gt(), all_valid()), std::invalid_argument);
  EXPECT_THROW(compute_metrics(prediction(), gt(), torch::ones({2, 3})), std::invalid_argument);
  // Undefined valid mask: every pixel with finite ground truth.
  EXPECT_EQ(compute_metrics(prediction(), gt(), torch::Tensor()).evaluated_pixels, 7);
}

TEST(Metrics, EmptyEvaluationIsNaN) {
  const auto m = compute_metrics(prediction(), gt(), torch::zeros({2, 4}), true);
  EXPECT_EQ(m.evaluated_pixels, 0);
  EXPECT_TRUE(std::isnan(m.epe));
  EXPECT_TRUE(std::isnan(m.bad_1));
  EXPECT_TRUE(std::isnan(m.density));
}

TEST(Metrics, AccumulatorMeanPerPairAndPixelWeighted) {
  MetricsAccumulator acc(true);
  acc.add(prediction(), gt(), all_valid());                                     // 7 evaluated, 6 predicted
  acc.add(torch::tensor({1.f, 2.f}).view({1, 2}), torch::tensor({1.f, 2.f}).view({1, 2}), torch::Tensor());
  // Only a hole: EPE undefined, left out of the per-pair EPE mean; bad-x 100 %.
  acc.add(torch::tensor({kNaN}).view({1, 1}), torch::tensor({5.f}).view({1, 1}), torch::Tensor());
  ASSERT_EQ(acc.pairs(), 3);

  const auto mean = acc.mean_per_pair();
  EXPECT_EQ(mean.evaluated_pixels, 10);
  EXPECT_NEAR(mean.epe, (13.4 / 6.0 + 0.0) / 2.0, 1e-6);
  EXPECT_NEAR(mean.bad_3, (100.0 * 3 / 7 + 0.0 + 100.0) / 3.0, 1e-9);
  EXPECT_NEAR(mean.density, (6.0 / 7.0 + 1.0 + 0.0) / 3.0, 1e-12);

  const auto pooled = acc.pixel_weighted();
  EXPECT_EQ(pooled.evaluated_pixels, 10);
  EXPECT_NEAR(pooled.epe, 13.4 / 8.0, 1e-6);
  EXPECT_NEAR(pooled.bad_3, 100.0 * 4 / 10, 1e-9);  // 2 errors + 2 holes
  EXPECT_NEAR(pooled.d1, 100.0 * 3 / 10, 1e-9);
  EXPECT_NEAR(pooled.density, 8.0 / 10.0, 1e-12);
}

}  // namespace
}  // namespace mlg_stereo
