// Faster forms of convolutions (the transposed 2-D and 3-D ones, the disparity head's and the initial
// disparity's one-channel outputs) and of Linear on many rows against libtorch's own, values and gradients.
#include <gtest/gtest.h>

#include "mlg_stereo/network/basic_conv3d.hpp"
#include "mlg_stereo/network/ops/cpu_volume_kernels.hpp"
#include "mlg_stereo/network/disparity_head.hpp"
#include "mlg_stereo/network/ops/doubling_transposed_conv.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"

namespace {

// The oneDNN route (inference, many rows) and the plain one (gradients, few rows) both equal Linear's forward.
TEST(LinearLayer, ConvolutionRouteEqualsLinearWithAndWithoutBias) {
  torch::manual_seed(13);
  for (bool bias : {true, false}) {
    torch::nn::Linear layer(torch::nn::LinearOptions(24, 40).bias(bias));
    auto x = torch::randn({3, mlg_stereo::kLinearConvolutionRows / 2 + 5, 24});  // over the threshold in all
    auto truth = layer->forward(x).detach();
    torch::Tensor fast;
    {
      torch::InferenceMode inference;
      fast = mlg_stereo::apply_linear(layer, x);
    }
    ASSERT_EQ(fast.sizes(), truth.sizes());
    EXPECT_TRUE(torch::allclose(fast, truth, 1e-5, 1e-5)) << "bias " << bias;
    // A transposed (non-contiguous) input and a few rows.
    auto xt = torch::randn({24, 5000}).t();
    EXPECT_TRUE(torch::allclose(mlg_stereo::apply_linear(layer, xt).detach(), layer->forward(xt).detach(), 1e-5, 1e-5));
    auto small = torch::randn({7, 24});
    EXPECT_TRUE(torch::allclose(mlg_stereo::apply_linear(layer, small), layer->forward(small), 0, 0));
  }
  torch::nn::Linear layer(8, 4);
  auto x = torch::randn({mlg_stereo::kLinearConvolutionRows + 1, 8}, torch::requires_grad());
  auto y = mlg_stereo::apply_linear(layer, x);
  ASSERT_TRUE(y.requires_grad()) << "training keeps gradients";
  auto g = torch::autograd::grad({y.sum()}, {x, layer->weight});
  auto g_truth = torch::autograd::grad({layer->forward(x).sum()}, {x, layer->weight});
  EXPECT_TRUE(torch::allclose(g[0], g_truth[0]));
  EXPECT_TRUE(torch::allclose(g[1], g_truth[1], 1e-4, 1e-4));
}

TEST(BasicConv3d, DoublingTransposedConvEqualsConvTranspose3d) {
  torch::manual_seed(11);
  auto x = torch::randn({2, 3, 3, 5, 7}, torch::kFloat64).requires_grad_();
  auto w = torch::randn({3, 4, 4, 4, 4}, torch::kFloat64).requires_grad_();
  auto truth = torch::conv_transpose3d(x, w, {}, 2, 1);
  auto ours = mlg_stereo::doubling_transposed_conv(x, w);
  ASSERT_EQ(ours.sizes(), truth.sizes());  // 2 x 4 x 6 x 10 x 14
  EXPECT_TRUE(torch::allclose(ours, truth, 1e-12, 1e-12));
  auto weights = torch::randn(truth.sizes(), torch::kFloat64);
  auto g_truth = torch::autograd::grad({(truth * weights).sum()}, {x, w});
  auto g_ours = torch::autograd::grad({(ours * weights).sum()}, {x, w});
  EXPECT_TRUE(torch::allclose(g_ours[0], g_truth[0], 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(g_ours[1], g_truth[1], 1e-12, 1e-12));
}

// The oneDNN call for inference equals libtorch's conv3d on a volume small enough for its slow reference loop,
// with stride, padding and bias; with gradients it is libtorch's own.
TEST(BasicConv3d, InferenceConv3dEqualsTorchConv3d) {
  torch::manual_seed(14);
  auto x = torch::randn({1, 6, 5, 9, 11}), w = torch::randn({4, 6, 3, 3, 3}), b = torch::randn({4});
  for (int64_t stride : {1, 2}) {
    auto truth = torch::conv3d(x, w, b, stride, 1);
    torch::Tensor ours;
    {
      torch::InferenceMode inference;
      ours = mlg_stereo::fast_conv3d(x, w, b, stride, 1);
    }
    ASSERT_EQ(ours.sizes(), truth.sizes());
    EXPECT_TRUE(torch::allclose(ours, truth, 1e-4, 1e-4)) << "stride " << stride;
  }
  auto wg = w.clone().requires_grad_();
  auto y = mlg_stereo::fast_conv3d(x, wg, {}, 1, 0);
  EXPECT_TRUE(y.requires_grad());
  EXPECT_TRUE(torch::allclose(y, torch::conv3d(x, wg), 1e-5, 1e-5));
}

TEST(DoublingDeconv2d, EqualsConvTranspose2dWithGradients) {
  torch::manual_seed(15);
  // Below kShuffledBelowOutputChannels one 3x3 convolution and a pixel shuffle, from it on four parity ones.
  for (int64_t out_channels : {int64_t{4}, mlg_stereo::kShuffledBelowOutputChannels}) {
    auto x = torch::randn({2, 3, 5, 7}, torch::kFloat64).requires_grad_();
    auto w = torch::randn({3, out_channels, 4, 4}, torch::kFloat64).requires_grad_();
    auto b = torch::randn({out_channels}, torch::kFloat64).requires_grad_();
    auto truth = torch::conv_transpose2d(x, w, b, 2, 1);
    auto ours = mlg_stereo::doubling_transposed_conv(x, w, b);
    ASSERT_EQ(ours.sizes(), truth.sizes());  // 2 x Cout x 10 x 14
    EXPECT_TRUE(torch::allclose(ours, truth, 1e-12, 1e-12)) << out_channels;
    auto weights = torch::randn(truth.sizes(), torch::kFloat64);
    auto g_truth = torch::autograd::grad({(truth * weights).sum()}, {x, w, b});
    auto g_ours = torch::autograd::grad({(ours * weights).sum()}, {x, w, b});
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(torch::allclose(g_ours[i], g_truth[i], 1e-12, 1e-12)) << out_channels << " " << i;
    auto unbiased = mlg_stereo::doubling_transposed_conv(x, w);
    EXPECT_TRUE(torch::allclose(unbiased, torch::conv_transpose2d(x, w, {}, 2, 1), 1e-12, 1e-12)) << out_channels;
  }
  // Through a module: k4 s2 p1 and kernel-equals-stride layers take the faster routes, another keeps libtorch's.
  torch::nn::ConvTranspose2d doubling(torch::nn::ConvTranspose2dOptions(3, 4, 4).stride(2).padding(1));
  torch::nn::ConvTranspose2d patches(torch::nn::ConvTranspose2dOptions(3, 4, 2).stride(2).bias(false));
  torch::nn::ConvTranspose2d other(torch::nn::ConvTranspose2dOptions(3, 4, 3).stride(2).padding(1));
  auto xf = torch::randn({1, 3, 6, 5});
  EXPECT_TRUE(torch::allclose(mlg_stereo::apply_transposed_conv2d(doubling, xf), doubling->forward(xf), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(mlg_stereo::apply_transposed_conv2d(patches, xf), patches->forward(xf), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(mlg_stereo::apply_transposed_conv2d(other, xf), other->forward(xf), 0, 0));
}

TEST(PatchDeconv2d, EqualsConvTranspose2dWithGradients) {
  torch::manual_seed(17);
  for (int64_t s : {2, 4}) {
    auto x = torch::randn({2, 3, 4, 5}, torch::kFloat64).requires_grad_();
    auto w = torch::randn({3, 5, s, s}, torch::kFloat64).requires_grad_();
    auto b = torch::randn({5}, torch::kFloat64).requires_grad_();
    auto truth = torch::conv_transpose2d(x, w, b, s);
    auto ours = mlg_stereo::patch_transposed_conv2d(x, w, b);
    ASSERT_EQ(ours.sizes(), truth.sizes());  // 2 x 5 x 4s x 5s
    EXPECT_TRUE(torch::allclose(ours, truth, 1e-12, 1e-12)) << s;
    auto weights = torch::randn(truth.sizes(), torch::kFloat64);
    auto g_truth = torch::autograd::grad({(truth * weights).sum()}, {x, w, b});
    auto g_ours = torch::autograd::grad({(ours * weights).sum()}, {x, w, b});
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(torch::allclose(g_ours[i], g_truth[i], 1e-12, 1e-12)) << s << " " << i;
    EXPECT_TRUE(torch::allclose(mlg_stereo::patch_transposed_conv2d(x, w), torch::conv_transpose2d(x, w, {}, s), 1e-12,
                                1e-12));
  }
  EXPECT_THROW(mlg_stereo::patch_transposed_conv2d(torch::zeros({1, 3, 2, 2}), torch::zeros({3, 2, 2, 3})), c10::Error);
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
  // The truth in float64: libtorch 2.6's float32 conv_transpose3d is wrong at this very size on AVX-512 CPUs.
  const auto truth = torch::conv_transpose3d(x.to(torch::kDouble), m->deconv->weight.detach().to(torch::kDouble), {}, 2, 1);
  EXPECT_TRUE(torch::allclose(m->forward(x).detach().to(torch::kDouble), truth, 1e-5, 1e-5));
}

// Inference folds the BatchNorm into the convolution: the same as convolution, BatchNorm's formula and
// LeakyReLU computed one after the other, also after the statistics change (the folded weights are remade).
TEST(BasicConv3d, FoldedBatchNormEqualsConvolutionThenNormInInference) {
  torch::manual_seed(17);
  for (int64_t stride : {1, 2}) {
    mlg_stereo::BasicConv3dOptions o;
    o.in_channels = 4;
    o.out_channels = 6;
    o.stride = stride;
    mlg_stereo::BasicConv3d m(o);
    {
      torch::NoGradGuard no_grad;
      m->bn->weight.uniform_(0.5, 2.0);
      m->bn->bias.normal_();
      m->bn->running_mean.normal_();
      m->bn->running_var.uniform_(0.2, 3.0);
    }
    m->eval();
    const auto x = torch::randn({1, 4, 6, 8, 10});
    const auto truth = [&] {
      torch::NoGradGuard no_grad;
      const auto& bn = m->bn;
      const auto view = [](const torch::Tensor& t) { return t.view({1, -1, 1, 1, 1}); };
      const auto y = torch::conv3d(x, m->conv->weight, {}, stride, 1);
      const auto normed = (y - view(bn->running_mean)) / torch::sqrt(view(bn->running_var) + bn->options.eps()) *
                              view(bn->weight) + view(bn->bias);
      return torch::leaky_relu(normed, 0.01);
    };
    torch::Tensor folded, refolded;
    {
      torch::InferenceMode inference;
      folded = m->forward(x);
    }
    EXPECT_TRUE(torch::allclose(folded, truth(), 1e-4, 1e-4)) << "stride " << stride;
    {
      torch::NoGradGuard no_grad;
      m->bn->running_mean.add_(0.75);  // as loading other weights would
    }
    {
      torch::InferenceMode inference;
      refolded = m->forward(x);
    }
    EXPECT_TRUE(torch::allclose(refolded, truth(), 1e-4, 1e-4)) << "stride " << stride << ": statistics changed";
    EXPECT_FALSE(torch::allclose(refolded, folded, 1e-3, 1e-3));
    m->train();  // training normalises with the batch's statistics: not folded
    EXPECT_FALSE(torch::allclose(m->forward(x).detach(), truth(), 1e-3, 1e-3));
  }
}

TEST(InitialDisparity, OneChannelConv3dKernelEqualsConv3d) {
  torch::manual_seed(16);
  // Widths for 32-column chunks (40), 8-column chunks (17) and the all-scalar path (5); depth and height edges.
  for (int64_t width : {40, 17, 5}) {
    auto x = torch::randn({2, 3, 4, 5, width});
    auto w = torch::randn({1, 3, 3, 3, 3}).requires_grad_();  // a parameter keeps its flag in inference
    const auto truth = torch::conv3d(x, w, {}, 1, 1).detach();
    {
      torch::InferenceMode inference;
      if (!mlg_stereo::cpu_volume_kernels_apply({x, w})) GTEST_SKIP() << "this CPU has no AVX2/FMA";
      const auto ours = mlg_stereo::one_channel_conv3d(x, w);
      ASSERT_EQ(ours.sizes(), truth.sizes());
      EXPECT_TRUE(torch::allclose(ours, truth, 1e-4, 1e-5)) << "width " << width << ": "
                                                            << (ours - truth).abs().max().item<float>();
    }
    // With gradients wanted: libtorch's convolution, and the gradient reaches the kernel.
    EXPECT_FALSE(mlg_stereo::cpu_volume_kernels_apply({x, w}));
    const auto trained = mlg_stereo::one_channel_conv3d(x, w);
    EXPECT_TRUE(trained.requires_grad());
    EXPECT_TRUE(torch::allclose(trained.detach(), truth, 1e-5, 1e-6));
  }
  EXPECT_THROW(mlg_stereo::one_channel_conv3d(torch::zeros({1, 3, 4, 4, 4}), torch::zeros({2, 3, 3, 3, 3})), c10::Error);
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
