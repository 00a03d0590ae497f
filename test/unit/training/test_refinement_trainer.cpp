// The learned refinement's trainer: it learns to correct a sub-pixel offset of the estimate on a textured pair
// (the exact truth known), the photometric term alone pulls an unlabelled pair's disparity towards its true
// shift, with SGBM's disparity as input it follows SGBM where the images cannot tell, a resumed run equals an
// uninterrupted one, and bad inputs are refused by name.
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/training/refinement_trainer.hpp"
#include "../test_support.hpp"

namespace mlg_stereo {
namespace {

namespace F = torch::nn::functional;

constexpr double kTrueDisparity = 6.0;

// A smooth random texture whose right view is the left one shifted by exactly 6 px: right(x - 6) = left(x).
RefinementSample textured_pair(uint64_t seed, int64_t h, int64_t w, double estimate_offset, bool labelled) {
  torch::manual_seed(seed);
  const auto coarse = torch::rand({1, 1, h / 3 + 1, (w + 16) / 3 + 1});
  const auto texture = F::interpolate(coarse, F::InterpolateFuncOptions()
                                                  .size(std::vector<int64_t>{h, w + 16})
                                                  .mode(torch::kBilinear)
                                                  .align_corners(true));
  RefinementSample s;
  s.name = "textured " + std::to_string(seed);
  s.left = texture.narrow(3, 8, w).contiguous();
  s.right = texture.narrow(3, 8 + 6, w).contiguous();
  s.estimate = torch::full({1, 1, h, w}, kTrueDisparity + estimate_offset);
  if (labelled) {
    s.truth = torch::full({1, 1, h, w}, kTrueDisparity);
    s.truth.narrow(3, 0, 8).zero_();  // unknown where the match leaves the right view
  }
  return s;
}

RefinementTrainerOptions small_options(int64_t steps) {
  RefinementTrainerOptions o;
  o.network.channels = 8;
  o.total_steps = steps;
  o.batch = 2;
  o.unlabelled_batch = 1;
  o.crop = 32;
  o.learning_rate = 3e-3;
  return o;
}

// Mean |refined - 6| of a pair whose estimate is `offset` px off, away from the left band.
double error_after(RefinementTrainer& trainer, double offset) {
  const auto s = textured_pair(99, 32, 64, offset, true);
  auto net = trainer.network();
  net->eval();
  torch::NoGradGuard no_grad;
  const auto refined = net->forward(s.left, s.right, s.estimate);
  net->train();
  return (refined - kTrueDisparity).abs().narrow(3, 8, 48).mean().item<double>();
}

TEST(RefinementTrainer, LearnsToCorrectASubPixelOffsetOfTheEstimate) {
  std::vector<RefinementSample> pairs;
  for (int i = 0; i < 6; ++i) pairs.push_back(textured_pair(10 + i, 32, 64, -1.5 + 0.6 * i, true));
  RefinementTrainer trainer(small_options(300), std::move(pairs));
  const double before = error_after(trainer, 0.7);
  RefinementStepReport last;
  while (!trainer.finished()) last = trainer.step();
  const double after = error_after(trainer, 0.7);
  std::cout << "0.7 px off: " << before << " px before, " << after << " px after 300 steps\n";
  EXPECT_LT(after, 0.3) << "before " << before;
  EXPECT_LT(last.supervised, last.input_error);
  EXPECT_EQ(trainer.steps_taken(), 300);
}

TEST(RefinementTrainer, PhotometricTermAlonePullsAnUnlabelledPairTowardsItsShift) {
  // The labelled pair is the truth itself (nothing to learn there); the unlabelled one starts 1 px off. Without
  // the photometric term (the control) nothing teaches the 1 px correction.
  const auto error_with_weight = [](double self_weight) {
    std::vector<RefinementSample> labelled{textured_pair(20, 32, 64, 0.0, true)};
    std::vector<RefinementSample> unlabelled{textured_pair(21, 32, 64, 1.0, false)};
    auto o = small_options(200);
    o.self_weight = self_weight;
    o.unlabelled_batch = 2;
    RefinementTrainer trainer(o, std::move(labelled), std::move(unlabelled));
    while (!trainer.finished()) trainer.step();
    return error_after(trainer, 1.0);
  };
  const double with = error_with_weight(50), without = error_with_weight(0);
  std::cout << "1 px off: " << with << " px after training with the photometric term, " << without
            << " px without\n";
  EXPECT_LT(with, 0.3);
  EXPECT_GT(without, 2 * with);
}

// On textureless pairs only SGBM's disparity tells the truth: with sgbm_input the refinement learns to follow
// it; the control without it cannot do better than the estimate.
TEST(RefinementTrainer, WithSgbmInputLearnsToFollowSgbmWhereTheImagesCannotTell) {
  const auto pair = [](uint64_t i, double offset) {
    RefinementSample s;
    s.name = "flat " + std::to_string(i);
    s.left = s.right = torch::full({1, 1, 32, 64}, 0.5);
    s.truth = torch::full({1, 1, 32, 64}, kTrueDisparity);
    s.estimate = s.truth + offset;
    s.sgbm = s.truth.clone();
    s.sgbm.narrow(3, 0, 8).fill_(std::nanf(""));  // SGBM leaves a band unanswered, as at the left edge
    return s;
  };
  const auto error_with = [&](bool sgbm_input) {
    std::vector<RefinementSample> pairs;
    for (int i = 0; i < 6; ++i) pairs.push_back(pair(i, -2.5 + 1.0 * i));
    auto o = small_options(300);
    o.network.sgbm_input = sgbm_input;
    RefinementTrainer trainer(o, std::move(pairs));
    while (!trainer.finished()) trainer.step();
    auto net = trainer.network();
    net->eval();
    torch::NoGradGuard no_grad;
    const auto test = pair(9, 1.7);
    const auto refined = net->forward(test.left, test.right, test.estimate, test.sgbm);
    return (refined - kTrueDisparity).abs().narrow(3, 8, 56).mean().item<double>();
  };
  const double with = error_with(true), without = error_with(false);
  std::cout << "1.7 px off, SGBM right: " << with << " px with SGBM as input, " << without << " px without\n";
  EXPECT_LT(with, 0.5);
  EXPECT_GT(without, 1.0);
}

TEST(RefinementTrainer, ResumedRunEqualsAnUninterruptedOne) {
  const test::ScratchDir dir;
  const auto make = [] {
    std::vector<RefinementSample> labelled{textured_pair(30, 32, 48, 0.5, true), textured_pair(31, 32, 48, -0.5, true)};
    return RefinementTrainer(small_options(6), std::move(labelled), {textured_pair(32, 32, 48, 0.3, false)});
  };
  auto whole = make();
  while (!whole.finished()) whole.step();
  auto first = make();
  for (int i = 0; i < 3; ++i) first.step();
  first.save_checkpoint(dir.file("checkpoint.safetensors"));
  auto second = make();
  second.load_checkpoint(dir.file("checkpoint.safetensors"));
  EXPECT_EQ(second.steps_taken(), 3);
  while (!second.finished()) second.step();
  const auto a = whole.network()->named_parameters(), b = second.network()->named_parameters();
  for (const auto& item : a) {
    EXPECT_TRUE(torch::allclose(item.value(), b[item.key()], 1e-6, 1e-7)) << item.key();
  }
  auto other = small_options(7);  // another schedule: its checkpoint is not this run's
  RefinementTrainer different(other, {textured_pair(30, 32, 48, 0.5, true)});
  EXPECT_THROW(different.load_checkpoint(dir.file("checkpoint.safetensors")), std::runtime_error);
}

// The trainer refuses `pair` with an std::invalid_argument whose message contains `name`.
void expect_refused_naming(const RefinementSample& pair, const std::string& name) {
  try {
    RefinementTrainer(small_options(1), {pair});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}

TEST(RefinementTrainer, RefusesMissingLabelsAndMismatchedPairsByName) {
  EXPECT_THROW(RefinementTrainer(small_options(1), {}), std::invalid_argument);
  auto bad = textured_pair(40, 32, 64, 0.0, true);
  bad.truth = torch::zeros({1, 1, 16, 64});
  expect_refused_naming(bad, "textured 40");
  auto mismatched = textured_pair(42, 32, 64, 0.0, true);
  mismatched.sgbm = torch::zeros({1, 1, 32, 63});
  expect_refused_naming(mismatched, "sgbm");
  auto o = small_options(1);
  o.crop = 2;
  EXPECT_THROW(RefinementTrainer(o, {textured_pair(41, 32, 64, 0.0, true)}), std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
