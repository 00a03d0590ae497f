// Faster forms of two convolutions (the hourglass's transposed 3-D convolution, the disparity head's
// one-channel output) against libtorch's own, values and gradients.
#include <gtest/gtest.h>

#include "mlg_stereo/network/basic_conv3d.hpp"
#include "mlg_stereo/network/disparity_head.hpp"

namespace {

TEST(BasicConv3d, DoublingTransposedConvEqualsConvTranspose3d) {
  torch::manual_seed(11);
  auto x = torch::randn({2, 3, 3, 5, 7}, torch::kFloat64).requires_grad_();
  auto w = torch::randn({3, 4, 4, 4, 4}, torch::kFloat64).requires_grad_();
  auto truth = torch::conv_transpose3d(x, w, {}, 2, 1);
  auto ours = mlg_stereo::doubling_transposed_conv3d(x, w);
  ASSERT_EQ(ours.sizes(), truth.sizes());  // 2 x 4 x 6 x 10 x 14
  EXPECT_TRUE(torch::allclose(ours, truth, 1e-12, 1e-12));
  auto weights = torch::randn(truth.sizes(), torch::kFloat64);
  auto g_truth = torch::autograd::grad({(truth * weights).sum()}, {x, w});
  auto g_ours = torch::autograd::grad({(ours * weights).sum()}, {x, w});
  EXPECT_TRUE(torch::allclose(g_ours[0], g_truth[0], 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(g_ours[1], g_truth[1], 1e-12, 1e-12));
}

TEST(BasicConv3d, TransposedModuleUsesItsRegisteredWeight) {
  torch::manual_seed(12);
  mlg_stereo::BasicConv3dOptions o;
  o.in_channels = 4;
  o.out_channels = 2;
  o.kernel = 4;
  o.stride = 2;
  o.padding = 1;
  o.transposed = true;
  o.norm_and_activation = false;
  mlg_stereo::BasicConv3d m(o);
  auto x = torch::randn({1, 4, 2, 3, 4});
  EXPECT_TRUE(torch::allclose(m->forward(x), torch::conv_transpose3d(x, m->deconv->weight, {}, 2, 1), 1e-5, 1e-5));
}

TEST(DisparityHead, OneChannelConvEqualsConv2d) {
  torch::manual_seed(13);
  auto x = torch::randn({2, 5, 4, 7}, torch::kFloat64).requires_grad_();
  auto w = torch::randn({1, 5, 3, 3}, torch::kFloat64).requires_grad_();
  auto b = torch::randn({1}, torch::kFloat64).requires_grad_();
  auto truth = torch::conv2d(x, w, b, 1, 1);
  auto ours = mlg_stereo::one_channel_conv3x3(x, w, b);
  ASSERT_EQ(ours.sizes(), truth.sizes());
  EXPECT_TRUE(torch::allclose(ours, truth, 1e-12, 1e-12));
  auto weights = torch::randn(truth.sizes(), torch::kFloat64);
  auto g_truth = torch::autograd::grad({(truth * weights).sum()}, {x, w, b});
  auto g_ours = torch::autograd::grad({(ours * weights).sum()}, {x, w, b});
  for (size_t i = 0; i < 3; ++i) EXPECT_TRUE(torch::allclose(g_ours[i], g_truth[i], 1e-12, 1e-12)) << i;
}

}  // namespace
