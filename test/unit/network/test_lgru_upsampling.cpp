// The LGRU upsampling path maps a constant 1/4-scale disparity c to 4c whatever the weights, because the
// softmax weights sum to one over the 3x3 neighbourhood. context_upsample pads that neighbourhood with zeros
// (IGEV's F.unfold), so on the outer 4-pixel frame of the full-resolution map (low-resolution parents on the
// border) part of the weight falls on zeros: the value there lies in [0, 4c] and is 4c only by chance.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/cpu_autocast.hpp"
#include "mlg_stereo/network/context_upsample.hpp"
#include "mlg_stereo/network/disparity_upsampler.hpp"
#include "mlg_stereo/network/local_global_recurrent_unit.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {
namespace {

constexpr int64_t kScale = 4;

// Interior must equal 4c exactly (to rounding), the frame must lie in [0, 4c].
void expect_constant_times_four(const torch::Tensor& up, double c) {
  const auto h = up.size(2), w = up.size(3);
  auto interior = up.slice(2, kScale, h - kScale).slice(3, kScale, w - kScale);
  EXPECT_LT((interior - kScale * c).abs().max().item<double>(), 1e-4 * kScale * c);
  EXPECT_GE(up.min().item<double>(), -1e-5);
  EXPECT_LE(up.max().item<double>(), kScale * c * (1 + 1e-5));
}

// Random weights move real mass onto the zero padding, so the frame is below 4c somewhere.
void expect_frame_reduced(const torch::Tensor& up, double c) {
  auto top = up.slice(2, 0, kScale);
  EXPECT_LT(top.min().item<double>(), kScale * c * (1 - 1e-3));
}

TEST(LgruUpsampling, ContextUpsampleOfConstantIsFourTimesConstant) {
  torch::manual_seed(1);
  const double c = 3.7;
  auto disparity = torch::full({2, 1, 5, 7}, c * kScale);  // context_upsample expects full-resolution px
  auto weights = torch::softmax(3 * torch::randn({2, 9, 5 * kScale, 7 * kScale}), 1);
  auto up = context_upsample(disparity, weights);
  ASSERT_EQ(up.sizes(), (std::vector<int64_t>{2, 1, 20, 28}));
  expect_constant_times_four(up, c);
  expect_frame_reduced(up, c);
}

TEST(LgruUpsampling, UpsamplerOfConstantIsFourTimesConstantInTrainAndEval) {
  torch::manual_seed(2);
  DisparityUpsampler upsampler(16);
  // Non-trivial BN statistics so that eval mode is not the identity.
  for (auto& buffer : upsampler->named_buffers()) {
    if (buffer.key().find("running_var") != std::string::npos) buffer.value().uniform_(0.5, 2.0);
    if (buffer.key().find("running_mean") != std::string::npos) buffer.value().normal_();
  }
  const double c = 11.25;
  auto hidden = torch::randn({2, 16, 5, 7});
  auto stem2x = torch::randn({2, DisparityUpsamplerImpl::kStemChannels, 10, 14});
  auto disparity = torch::full({2, 1, 5, 7}, c);
  for (bool train : {true, false}) {
    upsampler->train(train);
    torch::NoGradGuard no_grad;
    auto up = upsampler(hidden, disparity, stem2x);
    ASSERT_EQ(up.sizes(), (std::vector<int64_t>{2, 1, 20, 28}));
    expect_constant_times_four(up, c);
  }
}

TEST(LgruUpsampling, LgruUpsampleOfConstantIsFourTimesConstant) {
  torch::manual_seed(3);
  ModelConfig config;
  LocalGlobalRecurrentUnit lgru(config);
  const int64_t ch = config.hidden_dim;
  std::vector<torch::Tensor> context{torch::randn({1, 2 * ch, 6, 8}), torch::randn({1, 2 * ch, 3, 4}),
                                     torch::randn({1, 2 * ch, 2, 2})};
  auto gcv = torch::randn({6 * 8, config.latent_tokens, config.latent_dim});
  torch::NoGradGuard no_grad;
  auto state = lgru->prepare(context, gcv);
  const double c = 0.5;
  auto up = lgru->upsample(state, torch::full({1, 1, 6, 8}, c),
                           torch::randn({1, DisparityUpsamplerImpl::kStemChannels, 12, 16}));
  ASSERT_EQ(up.sizes(), (std::vector<int64_t>{1, 1, 24, 32}));
  expect_constant_times_four(up, c);
}

// Under the CPU's bf16 autocast (what RunSettings::bf16_features gives the final upsampling) the convolutions
// run in bf16 but the mask's softmax stays fp32: a constant still comes out as 4c to fp32 rounding, and a
// varied disparity within a small fraction of a pixel of the fp32 result.
TEST(LgruUpsampling, UpsamplerUnderBf16AutocastKeepsItsWeightsExactAndStaysCloseToFp32) {
  if (!cpu_runs_bf16()) GTEST_SKIP() << "this CPU has no AVX512-BF16 (or libtorch no oneDNN): bf16 not compared";
  torch::manual_seed(5);
  DisparityUpsampler upsampler(32);
  upsampler->eval();
  torch::InferenceMode guard;
  const auto hidden = torch::randn({1, 32, 12, 16});
  const auto stem2x = torch::randn({1, DisparityUpsamplerImpl::kStemChannels, 24, 32});
  const auto varied = torch::rand({1, 1, 12, 16}) * 16.0;  // up to 64 px at the full size
  const auto fp32 = upsampler(hidden, varied, stem2x);
  torch::Tensor bf16, constant;
  {
    const CpuBf16Autocast autocast(true);
    bf16 = upsampler(hidden, varied, stem2x);
    constant = upsampler(hidden, torch::full({1, 1, 12, 16}, 2.5), stem2x);
  }
  EXPECT_EQ(bf16.scalar_type(), torch::kFloat32);
  expect_constant_times_four(constant, 2.5);
  const double mean = (bf16 - fp32).abs().mean().item<double>();
  EXPECT_LT(mean, 0.05) << "mean |d_bf16 - d_fp32| px";
  EXPECT_GT(mean, 0.0) << "the convolutions did not run in bf16";
}

TEST(LgruUpsampling, RejectsMismatchedStem) {
  DisparityUpsampler upsampler(8);
  EXPECT_THROW(upsampler(torch::randn({1, 8, 4, 4}), torch::zeros({1, 1, 4, 4}),
                         torch::randn({1, DisparityUpsamplerImpl::kStemChannels, 9, 8})),
               c10::Error);
}

}  // namespace
}  // namespace mlg_stereo
