// The training objective against values computed by hand on tiny tensors (architecture.md 6).
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/training/sequence_loss.hpp"

namespace mlg_stereo {
namespace {

torch::Tensor t(std::vector<float> v) { return torch::tensor(v).view({1, 1, 1, static_cast<int64_t>(v.size())}); }

TEST(SequenceLoss, IterationWeightsFollowTheCodeVariantAndTheLiteralGamma) {
  SequenceLossOptions code, literal;
  literal.literal_gamma = true;
  // Code: gamma' = 0.9^(15/(N-1)); for N = 16 the first iteration weighs 0.9^15 whatever N is.
  EXPECT_NEAR(iteration_weight(0, 16, code), std::pow(0.9, 15.0), 1e-12);
  EXPECT_NEAR(iteration_weight(0, 4, code), std::pow(0.9, 15.0), 1e-12);
  EXPECT_NEAR(iteration_weight(2, 4, code), std::pow(0.9, 5.0), 1e-12);
  EXPECT_DOUBLE_EQ(iteration_weight(3, 4, code), 1.0);
  EXPECT_NEAR(iteration_weight(0, 4, literal), 0.729, 1e-12);
  EXPECT_NEAR(iteration_weight(1, 4, literal), 0.81, 1e-12);
  EXPECT_DOUBLE_EQ(iteration_weight(0, 1, code), 1.0);
}

TEST(SequenceLoss, HandComputedWithMasking) {
  // Pixels: gt 10, 20, 30, 200 (>= max 192: masked), 5 (valid 0: masked).
  const auto gt = t({10, 20, 30, 200, 5});
  const auto valid = t({1, 1, 1, 1, 0});
  const auto initial = t({10.5, 22, 30, 0, 100});  // smooth-L1: 0.5 * 0.25 = 0.125, 2 - 0.5 = 1.5, 0
  const auto d1 = t({11, 20, 30, 0, 0});           // |e| mean = 1/3
  const auto d2 = t({10, 21, 33, 0, 0});           // |e| mean = 4/3
  SequenceLossOptions literal;
  literal.literal_gamma = true;
  const auto loss = sequence_loss(initial, {d1, d2}, gt, valid, literal);
  EXPECT_EQ(loss.valid_pixels, 3);
  const double init = (0.125 + 1.5 + 0.0) / 3.0;
  const double iter = 0.9 * (1.0 / 3.0) + 1.0 * (4.0 / 3.0);
  EXPECT_NEAR(loss.initial.item<double>(), init, 1e-6);
  EXPECT_NEAR(loss.iterative.item<double>(), iter, 1e-6);
  EXPECT_NEAR(loss.total.item<double>(), init + iter, 1e-6);
  EXPECT_NEAR(loss.epe.item<double>(), 4.0 / 3.0, 1e-6);
  // Code variant with N = 2: gamma' = 0.9^15 for the first iteration.
  const auto code = sequence_loss(initial, {d1, d2}, gt, valid);
  EXPECT_NEAR(code.iterative.item<double>(), std::pow(0.9, 15.0) / 3.0 + 4.0 / 3.0, 1e-6);
}

TEST(SequenceLoss, GradientReachesEveryPrediction) {
  const auto gt = t({1, 2, 3});
  auto a = t({0, 0, 0}).requires_grad_(), b = t({0, 0, 0}).requires_grad_(), c = t({0, 0, 0}).requires_grad_();
  sequence_loss(a, {b, c}, gt, torch::ones_like(gt)).total.backward();
  EXPECT_GT(a.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(b.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(c.grad().abs().sum().item<double>(), 0.0);
}

TEST(SequenceLoss, NoValidPixelGivesZeroAndBadShapesThrow) {
  const auto gt = t({1, 2});
  const auto loss = sequence_loss(gt, {gt}, gt, torch::zeros_like(gt));
  EXPECT_EQ(loss.valid_pixels, 0);
  EXPECT_EQ(loss.total.item<double>(), 0.0);
  EXPECT_THROW(sequence_loss(gt, {}, gt, gt), std::invalid_argument);
  EXPECT_THROW(sequence_loss(t({1, 2, 3}), {gt}, gt, gt), std::invalid_argument);
  EXPECT_THROW(sequence_loss(gt, {t({1})}, gt, gt), std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
