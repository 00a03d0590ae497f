// The assembled LGRU: shapes at odd 1/4-scale sizes, gradient flow, parameter count and checkpoint keys.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/combined_geometry_volume.hpp"
#include "mlg_stereo/network/local_global_recurrent_unit.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {
namespace {

using Shape = std::vector<int64_t>;

// 1/4-scale grid 10 x 14: pool2x gives 5 x 7, then 3 x 4.
constexpr int64_t kH4 = 10, kW4 = 14;
const std::vector<Shape> kLevelSizes{{10, 14}, {5, 7}, {3, 4}};

struct Inputs {
  std::vector<torch::Tensor> context;
  torch::Tensor gcv, lookup, disparity, stem2x;
};

Inputs random_inputs(const ModelConfig& config, int64_t batch) {
  Inputs in;
  for (const auto& size : kLevelSizes) {
    in.context.push_back(torch::randn({batch, 2 * config.hidden_dim, size[0], size[1]}));
  }
  in.gcv = torch::randn({batch * kH4 * kW4, config.latent_tokens, config.latent_dim});
  in.lookup = torch::randn({batch, config.lookup_channels(), kH4, kW4});
  in.disparity = 10 * torch::rand({batch, 1, kH4, kW4});
  in.stem2x = torch::randn({batch, DisparityUpsamplerImpl::kStemChannels, 2 * kH4, 2 * kW4});
  return in;
}

void check_shapes(bool context_bias) {
  torch::manual_seed(8);
  ModelConfig config;
  config.gru_context_bias = context_bias;
  LocalGlobalRecurrentUnit lgru(config);
  const int64_t batch = 2;
  auto in = random_inputs(config, batch);
  torch::NoGradGuard no_grad;
  auto state = lgru->prepare(in.context, in.gcv);
  ASSERT_EQ(state.hidden.size(), 3u);
  EXPECT_EQ(state.biases.size(), context_bias ? 3u : 0u);
  EXPECT_EQ(state.context.size(), context_bias ? 0u : 3u);
  EXPECT_EQ(state.memory.keys.sizes(), (Shape{batch * kH4 * kW4, config.latent_tokens, config.query_dim}));
  auto d = in.disparity;
  for (int k = 0; k < 2; ++k) d = lgru->iterate_with_lookup(state, in.lookup, d);
  EXPECT_EQ(d.sizes(), (Shape{batch, 1, kH4, kW4}));
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(state.hidden[i].sizes(), (Shape{batch, config.hidden_dim, kLevelSizes[i][0], kLevelSizes[i][1]}));
    EXPECT_EQ(state.attention[i].sizes(), (Shape{batch, 1, kLevelSizes[i][0], kLevelSizes[i][1]}));
  }
  EXPECT_EQ(lgru->upsample(state, d, in.stem2x).sizes(), (Shape{batch, 1, 4 * kH4, 4 * kW4}));
  EXPECT_TRUE(torch::isfinite(d).all().item<bool>());
}

TEST(LgruRecurrentUnit, ShapesAtOddSizesWithContextBiases) { check_shapes(true); }

TEST(LgruRecurrentUnit, ShapesAtOddSizesWithConcatenatedContext) { check_shapes(false); }

TEST(LgruRecurrentUnit, GradientReachesEveryParameter) {
  torch::manual_seed(9);
  ModelConfig config;
  LocalGlobalRecurrentUnit lgru(config);
  lgru->train();
  auto in = random_inputs(config, 1);
  auto disparity = in.disparity.clone().requires_grad_(true);
  auto state = lgru->prepare(in.context, in.gcv);
  auto d1 = lgru->iterate_with_lookup(state, in.lookup, disparity);
  auto up = lgru->upsample(state, d1, in.stem2x);
  // Random projections: a plain sum would give the softmax weights a zero gradient on flat fields.
  auto loss = (d1 * torch::randn_like(d1)).sum() + (up * torch::randn_like(up)).sum();
  loss.backward();
  for (const auto& item : lgru->named_parameters()) {
    const auto& grad = item.value().grad();
    ASSERT_TRUE(grad.defined()) << item.key();
    EXPECT_GT(grad.abs().sum().item<double>(), 0.0) << item.key();
  }
  // The incoming disparity is detached, as in IGEV.
  EXPECT_FALSE(disparity.grad().defined());
}

int64_t parameter_count(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

TEST(LgruRecurrentUnit, ParameterCountMatchesEstimate) {
  // The design's parameter formula for the LGRU (estimate.py, params_non_vit()["LGRU"]) at the default sizes:
  // query encoder 14592 + cross-attention 37504 + motion encoder 238015 + 3 SGRUs 3934464
  // + context_zqr 1328256 + CAM/SAM 2146 + head incl. mask conv 334369 + upsampler 62665 = 5952011.
  EXPECT_EQ(parameter_count(*LocalGlobalRecurrentUnit(ModelConfig{})), 5952011);
}

// The motion encoder and head widths are configuration fields: narrowing them removes exactly the
// parameters that the formulas of its convolutions (and of gru04's wider input) give.
TEST(LgruRecurrentUnit, NarrowMotionEncoderAndHeadRemoveTheirParameters) {
  ModelConfig wide, narrow;
  narrow.motion_dim = 64;
  narrow.motion_branch_dim = 32;
  narrow.head_dim = 64;
  const int64_t ch = wide.hidden_dim, correlation_in = wide.query_dim + wide.lookup_channels();
  auto motion = [&](int64_t m, int64_t w) {
    return (correlation_in * w + w) + (w * w * 9 + w) + (49 * w + w) + (w * w * 9 + w) + (2 * w * (m - 1) * 9 + (m - 1));
  };
  auto head = [&](int64_t c) { return (ch * c * 9 + c) + (c * 9 + 1); };
  auto gru04 = [&](int64_t m) {  // small (1x1) and large (3x3) ConvGRU, three gates each, input m + ch
    const int64_t in = ch + m + ch;
    return 3 * (in * ch * 1 + ch) + 3 * (in * ch * 9 + ch);
  };
  const int64_t expected = (motion(128, 64) - motion(64, 32)) + (head(256) - head(64)) + (gru04(128) - gru04(64));
  EXPECT_EQ(parameter_count(*LocalGlobalRecurrentUnit(wide)) - parameter_count(*LocalGlobalRecurrentUnit(narrow)),
            expected);
  // And it runs: one iteration of the narrow unit at a small size.
  torch::manual_seed(9);
  LocalGlobalRecurrentUnit lgru(narrow);
  lgru->eval();
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> context;
  for (int64_t s : {1, 2, 4}) context.push_back(torch::randn({1, 2 * ch, 16 / s, 24 / s}));
  auto state = lgru->prepare(context, torch::randn({16 * 24, narrow.latent_tokens, narrow.latent_dim}));
  auto lookup = torch::randn({1, narrow.lookup_channels(), 16, 24});
  auto d = lgru->iterate_with_lookup(state, lookup, torch::rand({1, 1, 16, 24}) * 8);
  EXPECT_EQ(d.sizes(), (std::vector<int64_t>{1, 1, 16, 24}));
  EXPECT_TRUE(torch::isfinite(d).all().item<bool>());
}

TEST(LgruRecurrentUnit, CheckpointKeys) {
  LocalGlobalRecurrentUnit lgru(ModelConfig{});
  std::set<std::string> prefixes;
  for (const auto& item : lgru->named_parameters()) prefixes.insert(item.key().substr(0, item.key().find('.')));
  EXPECT_EQ(prefixes, (std::set<std::string>{"guidance", "motion_encoder", "gru04", "gru08", "gru16", "context_zqr",
                                             "cam", "sam", "disparity_head", "upsampler"}));
  auto params = lgru->named_parameters();
  for (const char* key : {"guidance.query_encoder.0.weight", "guidance.q.weight", "guidance.ffn.2.bias",
                          "motion_encoder.convc1.weight", "gru04.small_gru.convz.weight",
                          "gru16.large_gru.convq.bias", "context_zqr.2.weight", "cam.reduce.weight",
                          "sam.conv.weight", "disparity_head.conv2.bias", "upsampler.weight_conv.weight"}) {
    EXPECT_NE(params.find(key), nullptr) << key;
  }
  EXPECT_NE(lgru->named_buffers().find("upsampler.fuse_norm.running_var"), nullptr);
  ModelConfig concatenated;
  concatenated.gru_context_bias = false;
  EXPECT_EQ(LocalGlobalRecurrentUnit(concatenated)->named_parameters().find("context_zqr.0.weight"), nullptr);
}

TEST(LgruRecurrentUnit, IterateLooksUpTheVolume) {
  torch::manual_seed(10);
  ModelConfig config;
  LocalGlobalRecurrentUnit lgru(config);
  auto in = random_inputs(config, 1);
  const int64_t d4 = 16;
  auto volume = build_combined_volume(torch::randn({1, config.groups, d4, kH4, kW4}),
                                      torch::randn({1, kH4, kW4, kW4}), config.levels);
  torch::NoGradGuard no_grad;
  auto state_a = lgru->prepare(in.context, in.gcv);
  auto state_b = lgru->prepare(in.context, in.gcv);
  auto via_volume = lgru->iterate(state_a, volume, in.disparity);
  auto lookup = lookup_combined_volume(volume, in.disparity, config.radius);
  ASSERT_EQ(lookup.sizes(), (Shape{1, config.lookup_channels(), kH4, kW4}));
  auto via_lookup = lgru->iterate_with_lookup(state_b, lookup, in.disparity);
  EXPECT_TRUE(torch::allclose(via_volume, via_lookup));
}

TEST(LgruRecurrentUnit, RejectsWrongContextAndLookup) {
  ModelConfig config;
  LocalGlobalRecurrentUnit lgru(config);
  auto in = random_inputs(config, 1);
  torch::NoGradGuard no_grad;
  EXPECT_THROW(lgru->prepare({in.context[0], in.context[1]}, in.gcv), c10::Error);
  auto state = lgru->prepare(in.context, in.gcv);
  EXPECT_THROW(lgru->iterate_with_lookup(state, in.lookup.narrow(1, 0, 10), in.disparity), c10::Error);
}

}  // namespace
}  // namespace mlg_stereo
