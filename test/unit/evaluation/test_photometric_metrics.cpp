// Ground-truth-free measures against hand-computed values: a known shift, holes, inconsistency.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/evaluation/photometric_metrics.hpp"

namespace mlg_stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// A right image and the left one it gives with a constant shift d (left(x) = right(x - d)).
struct ShiftedPair {
  torch::Tensor left, right;
};

ShiftedPair shifted_pair(int64_t h, int64_t w, int64_t d) {
  torch::manual_seed(1);
  auto right = torch::rand({h, w}) * 255.0;
  auto left = torch::zeros({h, w});
  left.slice(1, d) = right.slice(1, 0, w - d);
  return {left, right};
}

TEST(PhotometricMetrics, TrueShiftGivesZeroErrorAndFullConsistency) {
  const auto p = shifted_pair(6, 40, 5);
  const auto d = torch::full({6, 40}, 5.0f);
  const auto m = photometric_metrics(p.left, p.right, d, d);
  EXPECT_NEAR(m.photometric_error, 0.0, 1e-4);
  // Left pixels x < 5 look outside the right image: inconsistent (no right estimate there).
  EXPECT_NEAR(m.lr_consistency, 100.0 * 35.0 / 40.0, 1e-6);
  EXPECT_DOUBLE_EQ(m.density, 1.0);
}

TEST(PhotometricMetrics, WrongShiftGivesTheBruteForceError) {
  const auto p = shifted_pair(4, 30, 3);
  const auto d = torch::full({4, 30}, 4.0f);
  double sum = 0;
  int n = 0;
  for (int y = 0; y < 4; ++y) {
    for (int x = 4; x < 30; ++x) {
      sum += std::abs(p.left[y][x].item<double>() - p.right[y][x - 4].item<double>());
      ++n;
    }
  }
  const auto right_d = torch::full({4, 30}, 3.0f);
  const auto m = photometric_metrics(p.left, p.right, d, right_d);
  EXPECT_NEAR(m.photometric_error, sum / n, 1e-3);
  // |4 - 3| = 1 is within the default 1 px for the 26 of 30 columns whose x - 4 lies in the image ...
  EXPECT_NEAR(m.lr_consistency, 100.0 * 26.0 / 30.0, 1e-9);
  EXPECT_DOUBLE_EQ(photometric_metrics(p.left, p.right, d, right_d, 0.5).lr_consistency, 0.0);  // ... not 0.5 px
}

TEST(PhotometricMetrics, HolesAreFilledFromTheBackgroundAndCountAsInconsistent) {
  auto d = torch::tensor({{2.0f, kNaN, kNaN, 6.0f, kNaN}});
  const auto filled = fill_holes_with_background(d);
  EXPECT_FLOAT_EQ(filled[0][1].item<float>(), 2.0f);  // min(2, 6)
  EXPECT_FLOAT_EQ(filled[0][2].item<float>(), 2.0f);
  EXPECT_FLOAT_EQ(filled[0][4].item<float>(), 6.0f);  // only a left neighbour
  EXPECT_TRUE(std::isnan(fill_holes_with_background(torch::full({1, 3}, kNaN))[0][0].item<float>()));
  const auto grey = torch::zeros({1, 5});
  // x = 2 (d 2 -> x_r 0, right 2) and x = 4 (d 3 -> x_r 1, |3 - 2| = 1) agree; the three holes do not.
  const auto sparse = torch::tensor({{kNaN, kNaN, 2.0f, kNaN, 3.0f}});
  const auto m = photometric_metrics(grey, grey, sparse, torch::full({1, 5}, 2.0f));
  EXPECT_DOUBLE_EQ(m.density, 0.4);
  EXPECT_DOUBLE_EQ(m.lr_consistency, 40.0);
  auto right = torch::full({1, 5}, 2.0f);
  right[0][1] = kNaN;  // a hole in the right view makes x = 4 inconsistent too
  EXPECT_DOUBLE_EQ(photometric_metrics(grey, grey, sparse, right).lr_consistency, 20.0);
}

TEST(PhotometricMetrics, RejectsMismatchedSizes) {
  EXPECT_THROW(photometric_metrics(torch::zeros({2, 3}), torch::zeros({2, 3}), torch::zeros({2, 4}),
                                   torch::zeros({2, 3})),
               std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
