// The operation counter of `bench --flops` against counts worked out by hand from the operators' definitions:
// convolutions (strided, grouped, transposed, 3-D), matrix products, the package's own attention and
// one-channel kernels; nested libtorch calls count once, and nothing counts outside a FlopCount.
#include <stdexcept>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/network/ops/cpu_attention_kernel.hpp"
#include "mlg_stereo/network/ops/cpu_volume_kernels.hpp"
#include "mlg_stereo/network/ops/flop_counter.hpp"
#include "mlg_stereo/network/stage_timer.hpp"

namespace mlg_stereo {
namespace {

template <typename F>
double counted(F&& f) {
  const FlopCount count;
  f();
  return count.flops();
}

TEST(FlopCounter, ConvolutionsCountTwiceTheirMultiplyAdds) {
  torch::InferenceMode inference;
  // 4 -> 6 channels in 2 groups, 3x3, stride 2, padding 1: 10x12 -> 5x6; each output takes 2 x 9 products.
  const auto x = torch::randn({1, 4, 10, 12}), w = torch::randn({6, 2, 3, 3});
  EXPECT_EQ(counted([&] { torch::conv2d(x, w, torch::randn({6}), 2, 1, 1, 2); }), 2.0 * (6 * 5 * 6) * (2 * 9));
  // Channels-last input (oneDNN's route) counts the same.
  const auto x_cl = x.contiguous(at::MemoryFormat::ChannelsLast);
  EXPECT_EQ(counted([&] { torch::conv2d(x_cl, w, {}, 2, 1, 1, 2); }), 2.0 * (6 * 5 * 6) * (2 * 9));
  // Transposed, 4 -> 3 channels, 4x4, stride 2: each of the 4 x 5 x 6 inputs spreads over 3 x 16 outputs.
  const auto xt = torch::randn({1, 4, 5, 6}), wt = torch::randn({4, 3, 4, 4});
  EXPECT_EQ(counted([&] { torch::conv_transpose2d(xt, wt, {}, 2, 1); }), 2.0 * (4 * 5 * 6) * (3 * 16));
  // 3-D, batch 2: 2 x 5 x 4 x 6 x 7 outputs of 3 x 27 products each.
  const auto x3 = torch::randn({2, 3, 4, 6, 7}), w3 = torch::randn({5, 3, 3, 3, 3});
  EXPECT_EQ(counted([&] { torch::conv3d(x3, w3, {}, 1, 1); }), 2.0 * (2 * 5 * 4 * 6 * 7) * (3 * 27));
}

TEST(FlopCounter, MatrixProductsCountTwoMnkEachOnce) {
  torch::InferenceMode inference;
  const auto a = torch::randn({7, 5}), b = torch::randn({5, 3});
  EXPECT_EQ(counted([&] { torch::mm(a, b); }), 2.0 * 7 * 5 * 3);
  EXPECT_EQ(counted([&] { torch::matmul(a, b); }), 2.0 * 7 * 5 * 3) << "matmul's mm counts once";
  const auto weight = torch::randn({3, 5}), bias = torch::randn({3});
  EXPECT_EQ(counted([&] { torch::nn::functional::linear(a, weight, bias); }), 2.0 * 7 * 5 * 3) << "addmm";
  const auto ba = torch::randn({2, 3, 4}), bb = torch::randn({2, 4, 6});
  EXPECT_EQ(counted([&] { torch::bmm(ba, bb); }), 2.0 * 2 * 3 * 4 * 6);
  EXPECT_EQ(counted([&] { torch::relu(ba); }), 0.0) << "element-wise operations are not counted";
}

TEST(FlopCounter, OwnKernelsAddTheirCounts) {
  torch::InferenceMode inference;
  // Attention: Q K^T (2 Lq Lk d) and the weighted sum (2 Lq Lk d) per item and head.
  const auto q = torch::randn({2, 3, 10, 16}), k = torch::randn({2, 3, 12, 16}), v = torch::randn({2, 3, 12, 16});
  if (fused_cpu_attention_applies(q, k, v)) {
    EXPECT_EQ(counted([&] { fused_cpu_attention(q, k, v); }), 4.0 * 2 * 3 * 10 * 12 * 16);
  } else {
    GTEST_SKIP() << "this CPU or build has no fused attention kernel (AVX2 + FMA)";
  }
  // The one-channel 3x3x3 classifier: 27 C products per output, whichever route runs.
  const auto x = torch::randn({1, 4, 5, 6, 7}), w = torch::randn({1, 4, 3, 3, 3});
  EXPECT_EQ(counted([&] { one_channel_conv3d(x, w); }), 2.0 * 27 * 4 * (5 * 6 * 7));
}

TEST(FlopCounter, CountsOnlyWhileOneLivesAndPerStage) {
  torch::InferenceMode inference;
  const auto a = torch::randn({8, 8});
  torch::mm(a, a);
  EXPECT_FALSE(counting_flops());
  EXPECT_EQ(flops_counted(), 0.0);
  const FlopCount count;
  EXPECT_THROW(FlopCount second, std::logic_error);
  StageTimer timer(torch::kCPU);
  torch::mm(a, a);
  timer.mark("one");
  torch::mm(a, a);
  torch::mm(a, a);
  timer.mark("two");
  EXPECT_EQ(timer.stages_flops().at("one"), 2.0 * 512);
  EXPECT_EQ(timer.stages_flops().at("two"), 4.0 * 512);
  EXPECT_EQ(count.flops(), 6.0 * 512);
}

}  // namespace
}  // namespace mlg_stereo
