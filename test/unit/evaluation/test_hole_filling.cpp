// The dense baselines' hole filling against values worked out by hand from the KITTI devkit's rule.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "mlg_stereo/evaluation/hole_filling.hpp"

namespace mlg_stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

TEST(HoleFilling, RowRunsTakeTheBackgroundAndEndsTheNearestEstimate) {
  // 6 x 3: row 0 has an interior run between 8 and 3 (background 3), holes at both ends; row 1 is empty;
  // row 2 is complete.
  std::vector<float> d = {kNaN, 8, kNaN, kNaN, 3, kNaN,  //
                          kNaN, kNaN, kNaN, kNaN, kNaN, kNaN,  //
                          1, 2, 3, 4, 5, 6};
  std::vector<float> rows_only = d;
  fill_holes_from_background(rows_only.data(), 6, 3, false);
  const std::vector<float> row0 = {8, 8, 3, 3, 3, 3};
  for (int x = 0; x < 6; ++x) EXPECT_FLOAT_EQ(rows_only[x], row0[x]) << x;
  for (int x = 0; x < 6; ++x) EXPECT_TRUE(std::isnan(rows_only[6 + x])) << "row without estimates stays empty";
  // With columns: the empty middle row lies between estimates above and below, not above the first or below
  // the last, so the devkit leaves it too; an empty top row takes the first row below.
  std::vector<float> top_empty = {kNaN, kNaN, 4, 7};
  fill_holes_from_background(top_empty.data(), 2, 2);
  EXPECT_FLOAT_EQ(top_empty[0], 4);
  EXPECT_FLOAT_EQ(top_empty[1], 7);
  fill_holes_from_background(d.data(), 6, 3);
  EXPECT_TRUE(std::isnan(d[6 + 2]));
  EXPECT_FLOAT_EQ(d[2], 3);
}

TEST(HoleFilling, FallbackFillsOnlyHoles) {
  std::vector<float> d = {1, kNaN, std::numeric_limits<float>::infinity(), 4};
  const std::vector<float> fallback = {9, 9, 9, 9};
  fill_holes_from(d.data(), fallback.data(), 4);
  EXPECT_EQ(d, (std::vector<float>{1, 9, 9, 4}));
}

TEST(HoleFilling, AnImageWithoutEstimatesStaysEmpty) {
  std::vector<float> d(12, kNaN);
  fill_holes_from_background(d.data(), 4, 3);
  for (float v : d) EXPECT_TRUE(std::isnan(v));
}

}  // namespace
}  // namespace mlg_stereo
