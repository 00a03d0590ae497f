// The learned full-resolution refinement: its features against a brute-force warp and box means, its residual
// bound, that it can learn to correct a sub-pixel offset on a textured pair, and its shape errors.
#include <cmath>
#include <iostream>
#include <stdexcept>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/network/full_resolution_refinement.hpp"

namespace mlg_stereo {
namespace {

// right(x - d) along row y, linear, clamped to the row: the warp written out pixel by pixel.
float warped(const torch::Tensor& right, int64_t y, double x_src) {
  const int64_t w = right.size(3);
  const double x = std::min(std::max(x_src, 0.0), static_cast<double>(w - 1));
  const int64_t x0 = std::min(static_cast<int64_t>(std::floor(x)), w - 2);
  const double a = x - x0;
  return static_cast<float>((1 - a) * right[0][0][y][x0].item<float>() + a * right[0][0][y][x0 + 1].item<float>());
}

// Mean over the k x k window of f(y, x), pixels outside the image counting as 0 (a zero-padded box filter).
template <class Fn>
double box_mean(int64_t h, int64_t w, int64_t y, int64_t x, int64_t k, Fn f) {
  double sum = 0;
  for (int64_t dy = -k / 2; dy <= k / 2; ++dy) {
    for (int64_t dx = -k / 2; dx <= k / 2; ++dx) {
      const int64_t yy = y + dy, xx = x + dx;
      if (yy >= 0 && yy < h && xx >= 0 && xx < w) sum += f(yy, xx);
    }
  }
  return sum / (k * k);
}

TEST(FullResolutionRefinement, FeaturesMatchABruteForceWarpAndBoxMeans) {
  torch::manual_seed(3);
  const int64_t h = 6, w = 9, max_offset = 2;
  const auto left = torch::rand({1, 1, h, w}), right = torch::rand({1, 1, h, w});
  const auto disparity = torch::rand({1, 1, h, w}) * 6 - 1;  // some warps leave the image on both sides
  const auto f = refinement_features(left, right, disparity, max_offset);
  ASSERT_EQ(f.size(1), refinement_feature_channels(max_offset));
  ASSERT_EQ(f.size(1), 8);
  const auto d = [&](int64_t y, int64_t x) { return static_cast<double>(disparity[0][0][y][x].item<float>()); };
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      EXPECT_FLOAT_EQ(f[0][0][y][x].item<float>(), left[0][0][y][x].item<float>());
      EXPECT_NEAR(f[0][1][y][x].item<float>(), warped(right, y, x - d(y, x)), 1e-5);
      for (int64_t o = -max_offset; o <= max_offset; ++o) {
        const double cost = box_mean(h, w, y, x, 3, [&](int64_t yy, int64_t xx) {
          return std::abs(left[0][0][yy][xx].item<float>() - warped(right, yy, xx - d(yy, xx) - o));
        });
        EXPECT_NEAR(f[0][2 + o + max_offset][y][x].item<float>(), 10 * cost, 1e-4) << y << " " << x << " " << o;
      }
      const double deviation = d(y, x) - box_mean(h, w, y, x, 5, d);
      EXPECT_NEAR(f[0][7][y][x].item<float>(), std::min(std::max(deviation, -8.0), 8.0) / 8, 1e-5);
    }
  }
}

TEST(FullResolutionRefinement, ResidualIsBoundedAndNothingWhenTheLastLayerIsZero) {
  torch::manual_seed(4);
  FullResolutionRefinementOptions options;
  options.channels = 8;
  FullResolutionRefinement net(options);
  const auto left = torch::rand({2, 1, 16, 24}), right = torch::rand({2, 1, 16, 24});
  const auto disparity = torch::rand({2, 1, 16, 24}) * 10;
  torch::NoGradGuard no_grad;
  for (auto& p : net->named_parameters()) {
    if (p.key().rfind("out.", 0) == 0) p.value().zero_();
  }
  EXPECT_TRUE(torch::equal(net->forward(left, right, disparity), disparity));
  for (auto& p : net->parameters()) p.uniform_(-5, 5);  // saturates the tanh
  const auto residual = net->forward(left, right, disparity) - disparity;
  EXPECT_LE(residual.abs().max().item<double>(), options.max_residual + 1e-5);
  EXPECT_GT(residual.abs().max().item<double>(), 1.0);
}

TEST(FullResolutionRefinement, LearnsToCorrectASubPixelOffsetOnATexturedPair) {
  torch::manual_seed(5);
  const int64_t h = 24, w = 48;
  const double true_disparity = 6.0;
  // A smooth random texture; the right view is the left one shifted by exactly 6 px: right(x - 6) = left(x).
  const auto coarse = torch::rand({1, 1, h / 4 + 1, (w + 16) / 4 + 1});
  const auto texture = torch::nn::functional::interpolate(
      coarse, torch::nn::functional::InterpolateFuncOptions().size(std::vector<int64_t>{h, w + 16}).mode(torch::kBilinear)
                  .align_corners(true));
  const auto left = texture.narrow(3, 8, w).contiguous(), right = texture.narrow(3, 8 + 6, w).contiguous();
  FullResolutionRefinementOptions options;
  options.channels = 8;
  FullResolutionRefinement net(options);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(3e-3));
  const auto error_of = [&](const torch::Tensor& start) {
    torch::NoGradGuard no_grad;
    return (net->forward(left, right, start) - true_disparity).abs().narrow(3, 8, w - 16).mean().item<double>();
  };
  const auto test_start = torch::full({1, 1, h, w}, true_disparity + 0.7);
  const double before = error_of(test_start);
  for (int step = 0; step < 300; ++step) {
    const auto start = true_disparity + (torch::rand({1, 1, 1, 1}) * 3 - 1.5).expand({1, 1, h, w});
    const auto loss = (net->forward(left, right, start) - true_disparity).abs().narrow(3, 8, w - 16).mean();
    adam.zero_grad();
    loss.backward();
    adam.step();
  }
  const double after = error_of(test_start);
  std::cout << "0.7 px off: " << before << " px before training, " << after << " px after\n";
  EXPECT_LT(after, 0.3) << "started 0.7 px off: before training " << before << " px, after " << after << " px";
  EXPECT_LT(after, before);
}

TEST(FullResolutionRefinement, MismatchedShapesNameThemselves) {
  const auto a = torch::zeros({1, 1, 8, 8}), b = torch::zeros({1, 1, 8, 9});
  try {
    refinement_features(a, b, a, 4);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("[1 x 1 x 8 x 9]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(refinement_features(torch::zeros({8, 8}), torch::zeros({8, 8}), torch::zeros({8, 8}), 4),
               std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
