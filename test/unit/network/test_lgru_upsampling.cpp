// The LGRU upsampling path maps a constant 1/4-scale disparity c to 4c whatever the weights, because the
// softmax weights sum to one over the 3x3 neighbourhood. context_upsample pads that neighbourhood with zeros
// (IGEV's F.unfold), so on the outer 4-pixel frame of the full-resolution map (low-resolution parents on the
// border) part of the weight falls on zeros: the value there lies in [0, 4c] and is 4c only by chance.
#include <gtest/gtest.h>

#include <torch/torch.h>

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

TEST(LgruUpsampling, RejectsMismatchedStem) {
  DisparityUpsampler upsampler(8);
  EXPECT_THROW(upsampler(torch::randn({1, 8, 4, 4}), torch::zeros({1, 1, 4, 4}),
                         torch::randn({1, DisparityUpsamplerImpl::kStemChannels, 9, 8})),
               c10::Error);
}

}  // namespace
}  // namespace mlg_stereo
