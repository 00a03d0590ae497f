// CGEV pyramid and lookup against hand-computed linear interpolation (architecture.md 3.3, 5.2 step 2).
#include <cmath>

#include <gtest/gtest.h>

#include "mlg_stereo/network/combined_geometry_volume.hpp"

namespace {

using mlg_stereo::build_combined_volume;
using mlg_stereo::lookup_combined_volume;

// Linear interpolation of row[0..n) at pos, zero outside the row.
double interpolate(const std::vector<double>& row, double pos) {
  const double lower = std::floor(pos), a = pos - lower;
  auto at = [&](double i) {
    return (i < 0 || i >= static_cast<double>(row.size())) ? 0.0 : row[static_cast<size_t>(i)];
  };
  return (1 - a) * at(lower) + a * at(lower + 1);
}

TEST(LgcvLookup, PyramidAveragesPairs) {
  torch::manual_seed(5);
  auto gev = torch::randn({2, 3, 7, 2, 3}, torch::kFloat64);  // odd D: the last bin is dropped
  auto apc = torch::randn({2, 2, 3, 9}, torch::kFloat64);
  const auto v = build_combined_volume(gev, apc, 3);
  ASSERT_EQ(v.geometry.size(), 3u);
  EXPECT_EQ(v.geometry[1].sizes(), (std::vector<int64_t>{2, 3, 3, 2, 3}));
  EXPECT_EQ(v.geometry[2].sizes(), (std::vector<int64_t>{2, 3, 1, 2, 3}));
  EXPECT_EQ(v.all_pairs[1].sizes(), (std::vector<int64_t>{2, 2, 3, 4}));
  EXPECT_EQ(v.all_pairs[2].sizes(), (std::vector<int64_t>{2, 2, 3, 2}));
  for (int64_t d = 0; d < 3; ++d) {
    auto expected = (gev.select(2, 2 * d) + gev.select(2, 2 * d + 1)) / 2;
    EXPECT_TRUE(torch::allclose(v.geometry[1].select(2, d), expected, 1e-12, 1e-12));
  }
  for (int64_t t = 0; t < 4; ++t) {
    auto expected = (apc.select(3, 2 * t) + apc.select(3, 2 * t + 1)) / 2;
    EXPECT_TRUE(torch::allclose(v.all_pairs[1].select(3, t), expected, 1e-12, 1e-12));
  }
  auto l2 = (apc.select(3, 0) + apc.select(3, 1) + apc.select(3, 2) + apc.select(3, 3)) / 4;
  EXPECT_TRUE(torch::allclose(v.all_pairs[2].select(3, 0), l2, 1e-12, 1e-12));
}

TEST(LgcvLookup, HandComputedTaps) {
  // One pixel, one group, D = 4 bins with values 1..4; APC row over W = 1 column is irrelevant here.
  auto gev = torch::tensor({1.0, 2.0, 3.0, 4.0}, torch::kFloat64).view({1, 1, 4, 1, 1});
  auto apc = torch::tensor({10.0}, torch::kFloat64).view({1, 1, 1, 1});
  const auto v = build_combined_volume(gev, apc, 1);
  auto taps = [&](double d) {
    auto out = lookup_combined_volume(v, torch::full({1, 1, 1, 1}, d, torch::kFloat64), 2).flatten();
    return std::vector<double>(out.data_ptr<double>(), out.data_ptr<double>() + out.numel());
  };
  // d = 2.5: GEV at 0.5, 1.5, 2.5, 3.5 (half of bin 3, half outside), 4.5 (outside);
  // APC at x - d = -2.5 + k: only k = 2 (position -0.5) reaches column 0 with weight 0.5.
  const std::vector<double> a = {1.5, 2.5, 3.5, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0};
  // d = -0.5: GEV at -2.5 .. 1.5; APC at 0.5 + k, so k = -1 (-0.5) and k = 0 (0.5) each get half of column 0.
  const std::vector<double> b = {0.0, 0.0, 0.5, 1.5, 2.5, 0.0, 5.0, 5.0, 0.0, 0.0};
  // d = 0: integer positions, exact values.
  const std::vector<double> c = {0.0, 0.0, 1.0, 2.0, 3.0, 0.0, 0.0, 10.0, 0.0, 0.0};
  const auto ta = taps(2.5), tb = taps(-0.5), tc = taps(0.0);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(ta[i], a[i], 1e-12) << i;
    EXPECT_NEAR(tb[i], b[i], 1e-12) << i;
    EXPECT_NEAR(tc[i], c[i], 1e-12) << i;
  }
}

TEST(LgcvLookup, MatchesLoopReferenceOnBothLevels) {
  torch::manual_seed(11);
  const int64_t b = 2, g = 3, d4 = 8, h = 2, w = 6, radius = 3, k = 2 * radius + 1;
  auto gev = torch::randn({b, g, d4, h, w}, torch::kFloat64);
  auto apc = torch::randn({b, h, w, w}, torch::kFloat64);
  auto disparity = torch::rand({b, 1, h, w}, torch::kFloat64) * (d4 + 6) - 3;  // reaches past both ends
  disparity[0][0][0][0] = 2.0;                                                  // exact integer taps too
  disparity[1][0][1][5] = 5.0;
  const auto v = build_combined_volume(gev, apc, 2);
  const auto out = lookup_combined_volume(v, disparity, radius);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{b, 2 * (g + 1) * k, h, w}));
  for (int64_t n = 0; n < b; ++n)
    for (int64_t y = 0; y < h; ++y)
      for (int64_t x = 0; x < w; ++x) {
        const double d = disparity[n][0][y][x].item<double>();
        for (int64_t level = 0; level < 2; ++level) {
          const double scale = level == 0 ? 1.0 : 2.0;
          const int64_t base = level * (g + 1) * k;
          for (int64_t grp = 0; grp < g; ++grp) {
            auto t = v.geometry[level][n][grp].select(1, y).select(1, x).contiguous();
            std::vector<double> row(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
            for (int64_t j = -radius; j <= radius; ++j)
              EXPECT_NEAR(out[n][base + grp * k + j + radius][y][x].item<double>(), interpolate(row, d / scale + j),
                          1e-12);
          }
          auto t = v.all_pairs[level][n][y][x].contiguous();
          std::vector<double> row(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
          for (int64_t j = -radius; j <= radius; ++j)
            EXPECT_NEAR(out[n][base + g * k + j + radius][y][x].item<double>(),
                        interpolate(row, (static_cast<double>(x) - d) / scale + j), 1e-12);
        }
      }
}

TEST(LgcvLookup, AgreesWithGridSampleAlignCorners) {
  torch::manual_seed(12);
  const int64_t g = 2, d4 = 8, h = 3, w = 5, radius = 4;
  auto gev = torch::randn({1, g, d4, h, w});
  auto apc = torch::randn({1, h, w, w});
  auto disparity = torch::rand({1, 1, h, w}) * 10 - 1;
  const auto v = build_combined_volume(gev, apc, 1);
  const auto out = lookup_combined_volume(v, disparity, radius);
  // IGEV's sampler: every pixel's GEV column as a 1 x D strip, sampled with align_corners = true.
  auto strips = gev.permute({0, 3, 4, 1, 2}).reshape({h * w, g, 1, d4});
  auto dx = torch::arange(-radius, radius + 1, torch::kFloat32).view({1, 1, -1});
  auto pos = disparity.reshape({h * w, 1, 1}) + dx;                                    // hw x 1 x 9
  auto grid = torch::stack({2 * pos / (d4 - 1) - 1, torch::zeros_like(pos)}, -1);    // hw x 1 x 9 x 2
  auto sampled = torch::grid_sampler(strips, grid, 0, 0, true);                        // hw x G x 1 x 9
  auto expected = sampled.reshape({h, w, g * (2 * radius + 1)}).permute({2, 0, 1});
  EXPECT_TRUE(torch::allclose(out[0].narrow(0, 0, g * (2 * radius + 1)), expected, 1e-5, 1e-5));
}

TEST(LgcvLookup, RejectsBadDisparityShape) {
  const auto v = build_combined_volume(torch::zeros({1, 2, 8, 2, 4}), torch::zeros({1, 2, 4, 4}), 2);
  EXPECT_THROW(lookup_combined_volume(v, torch::zeros({1, 2, 2, 4}), 4), c10::Error);
}

}  // namespace
