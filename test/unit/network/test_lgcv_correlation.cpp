// GAPC, GWC and APC against explicit loops (architecture.md 3.2, 3.3).
#include <gtest/gtest.h>

#include "mlg_stereo/network/correlation.hpp"
#include "mlg_stereo/network/ops/cpu_volume_kernels.hpp"

namespace {

using mlg_stereo::correlation_volumes;

struct Features {
  torch::Tensor left, right;  // B x C x H x W, float64
};

Features random_features(int64_t b, int64_t c, int64_t h, int64_t w) {
  torch::manual_seed(3);
  return {torch::randn({b, c, h, w}, torch::kFloat64), torch::randn({b, c, h, w}, torch::kFloat64)};
}

// Corr[b,g,z,y,x] = mean_{c in g} l[b,c,y,x] r[b,c,y,x-z], 0 where x < z.
torch::Tensor loop_group_correlation(const Features& f, int64_t groups) {
  const auto b = f.left.size(0), c = f.left.size(1), h = f.left.size(2), w = f.left.size(3), cg = c / groups;
  auto l = f.left.accessor<double, 4>();
  auto r = f.right.accessor<double, 4>();
  auto out = torch::zeros({b, groups, w, h, w}, torch::kFloat64);
  auto o = out.accessor<double, 5>();
  for (int64_t n = 0; n < b; ++n)
    for (int64_t g = 0; g < groups; ++g)
      for (int64_t z = 0; z < w; ++z)
        for (int64_t y = 0; y < h; ++y)
          for (int64_t x = z; x < w; ++x) {
            double s = 0.0;
            for (int64_t ch = g * cg; ch < (g + 1) * cg; ++ch) s += l[n][ch][y][x] * r[n][ch][y][x - z];
            o[n][g][z][y][x] = s / static_cast<double>(cg);
          }
  return out;
}

// APC[b,y,x,x'] = sum_c l[b,c,y,x] r[b,c,y,x'].
torch::Tensor loop_all_pairs(const Features& f) {
  const auto b = f.left.size(0), c = f.left.size(1), h = f.left.size(2), w = f.left.size(3);
  auto l = f.left.accessor<double, 4>();
  auto r = f.right.accessor<double, 4>();
  auto out = torch::zeros({b, h, w, w}, torch::kFloat64);
  auto o = out.accessor<double, 4>();
  for (int64_t n = 0; n < b; ++n)
    for (int64_t y = 0; y < h; ++y)
      for (int64_t x = 0; x < w; ++x)
        for (int64_t t = 0; t < w; ++t) {
          double s = 0.0;
          for (int64_t ch = 0; ch < c; ++ch) s += l[n][ch][y][x] * r[n][ch][y][t];
          o[n][y][x][t] = s;
        }
  return out;
}

TEST(LgcvCorrelation, GroupAllPairsMatchesLoops) {
  const auto f = random_features(2, 12, 5, 9);
  const auto expected = loop_group_correlation(f, 3);
  for (int64_t rows : {0, 1, 2, 5, 7}) {  // row blocks with and without a remainder give the same volume
    const auto v = correlation_volumes(f.left, f.right, 3, rows);
    ASSERT_EQ(v.group_all_pairs.sizes(), expected.sizes());
    EXPECT_TRUE(torch::allclose(v.group_all_pairs, expected, 1e-12, 1e-12)) << "rows_per_block " << rows;
  }
}

TEST(LgcvCorrelation, AllPairsMatchesLoopsAndGroupSum) {
  const auto f = random_features(2, 8, 3, 7);
  const auto v = correlation_volumes(f.left, f.right, 4, 2);
  const auto expected = loop_all_pairs(f);
  ASSERT_EQ(v.all_pairs.sizes(), expected.sizes());
  EXPECT_TRUE(torch::allclose(v.all_pairs, expected, 1e-12, 1e-12));
  // The spec's relation: APC[x, x - z] = (C/G) * sum_g GAPC[g, z, x] where x >= z.
  auto gsum = v.group_all_pairs.sum(1) * 2.0;  // B x Z x H x W
  auto a = expected.accessor<double, 4>();
  auto s = gsum.accessor<double, 4>();
  for (int64_t y = 0; y < 3; ++y)
    for (int64_t x = 0; x < 7; ++x)
      for (int64_t z = 0; z <= x; ++z) EXPECT_NEAR(s[1][z][y][x], a[1][y][x][x - z], 1e-12);
}

TEST(LgcvCorrelation, GroupWiseSliceIsTheFirstDisparities) {
  const auto f = random_features(1, 8, 2, 16);
  const auto v = correlation_volumes(f.left, f.right, 2);
  const auto gwc = mlg_stereo::group_wise_correlation(v.group_all_pairs, 8);
  ASSERT_EQ(gwc.sizes(), (std::vector<int64_t>{1, 2, 8, 2, 16}));
  EXPECT_TRUE(torch::allclose(gwc, loop_group_correlation(f, 2).narrow(2, 0, 8), 1e-12, 1e-12));
  EXPECT_THROW(mlg_stereo::group_wise_correlation(v.group_all_pairs, 17), c10::Error);
}

TEST(LgcvCorrelation, FloatInputsMatchDouble) {
  const auto f = random_features(1, 16, 4, 24);
  const auto d = correlation_volumes(f.left, f.right, 8);
  const auto s = correlation_volumes(f.left.to(torch::kFloat32), f.right.to(torch::kFloat32), 8);
  EXPECT_EQ(s.group_all_pairs.scalar_type(), torch::kFloat32);
  EXPECT_TRUE(torch::allclose(s.group_all_pairs.to(torch::kFloat64), d.group_all_pairs, 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(s.all_pairs.to(torch::kFloat64), d.all_pairs, 1e-5, 1e-4));
}

TEST(LgcvCorrelation, DirectInferenceKernelMatchesLoops) {
  const auto f = random_features(2, 16, 3, 21);  // 21 columns: vector chunks of 8 and a scalar tail per shift
  const auto left = f.left.to(torch::kFloat32), right = f.right.to(torch::kFloat32);
  torch::InferenceMode inference;
  if (!mlg_stereo::cpu_volume_kernels_apply({left, right})) GTEST_SKIP() << "this CPU has no AVX2/FMA";
  const auto expected_group = loop_group_correlation(f, 4);
  const auto expected_pairs = loop_all_pairs(f);
  for (const auto& v : {mlg_stereo::direct_correlation_volumes(left, right, 4), correlation_volumes(left, right, 4)}) {
    ASSERT_EQ(v.group_all_pairs.sizes(), expected_group.sizes());
    ASSERT_EQ(v.all_pairs.sizes(), expected_pairs.sizes());
    EXPECT_TRUE(torch::allclose(v.group_all_pairs.to(torch::kFloat64), expected_group, 1e-5, 1e-5));
    EXPECT_TRUE(torch::allclose(v.all_pairs.to(torch::kFloat64), expected_pairs, 1e-5, 1e-4));
  }
  // Strided inputs (a channel slice) are read as their values.
  const auto wide = torch::cat({left, right}, 1);
  const auto sliced = mlg_stereo::direct_correlation_volumes(wide.narrow(1, 0, 16), wide.narrow(1, 16, 16), 4);
  EXPECT_TRUE(torch::allclose(sliced.group_all_pairs.to(torch::kFloat64), expected_group, 1e-5, 1e-5));
}

TEST(LgcvCorrelation, DirectKernelLeavesTrainingToTheBlockedPath) {
  const auto f = random_features(1, 8, 2, 12);
  const auto left = f.left.to(torch::kFloat32).requires_grad_(), right = f.right.to(torch::kFloat32);
  EXPECT_FALSE(mlg_stereo::cpu_volume_kernels_apply({left, right}));
  const auto v = correlation_volumes(left, right, 2);
  EXPECT_TRUE(v.group_all_pairs.requires_grad());  // gradients reach the features
  EXPECT_FALSE(mlg_stereo::cpu_volume_kernels_apply({f.left, f.right}));  // float64
}

TEST(LgcvCorrelation, RejectsIndivisibleGroups) {
  const auto f = random_features(1, 10, 2, 4);
  EXPECT_THROW(correlation_volumes(f.left, f.right, 4), c10::Error);
}

}  // namespace
