// Initial disparity, parameter counts against the design notes' parameter counter (estimate.py, kept with
// the design notes outside this repository), GCV chunking and the LGCV's shapes and checkpoint keys.
#include <gtest/gtest.h>

#include "lgcv_test_reference.hpp"
#include "mlg_stereo/network/local_global_cost_volume.hpp"

namespace {

using mlg_stereo::ModelConfig;

int64_t count(const torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

TEST(LgcvInitialDisparity, SoftArgminOfKnownDistributions) {
  auto logits = torch::zeros({1, 8, 1, 3});
  logits[0][5][0][0] = 100.0;                          // sharp peak at bin 5
  logits[0][2][0][1] = logits[0][6][0][1] = 100.0;     // equal two-bin mix -> the mean, 4
  // uniform at pixel 2 -> (D - 1) / 2
  auto d = mlg_stereo::soft_argmin(logits);
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{1, 1, 1, 3}));
  EXPECT_NEAR(d[0][0][0][0].item<double>(), 5.0, 1e-5);
  EXPECT_NEAR(d[0][0][0][1].item<double>(), 4.0, 1e-5);
  EXPECT_NEAR(d[0][0][0][2].item<double>(), 3.5, 1e-5);
}

TEST(LgcvInitialDisparity, ClassifierOutputInRange) {
  torch::NoGradGuard guard;
  ModelConfig config;
  mlg_stereo::InitialDisparity m(config);
  auto d0 = m->forward(torch::randn({2, config.groups, 16, 8, 8}) * 10);
  ASSERT_EQ(d0.sizes(), (std::vector<int64_t>{2, 1, 8, 8}));
  EXPECT_GE(d0.min().item<double>(), 0.0);
  EXPECT_LE(d0.max().item<double>(), 15.0);
}

// Expected values: the design's parameter formulas (estimate.py) for the default config (dim 128, G 8, C 128, L 8, Ce 64,
// Cctx 64, sr 8, 3 BABs; conv3d + BN = a*b*k^3 + 2b; fatt(cv) = 128*64 + 128 + 64*cv + cv):
//   LCV = corr_stem c3(8,8) 1744 + fatt(8) 8840 + hourglass 418192 + classifier 8*27 216     = 428992 (0.43 M)
//   GCV = patch embed 49520 + L*C 1024 + latent xattn 99584 + 3 * (disparity attn 99584 + LSA 222912
//         + GSA 2836672)                                                               = 9627632 (9.63 M)
//   spx = spx4 (128*24*9 + 24*24*9) + spx2 (24*32*16 + 64*64*9) + spx (64*9*16 + 9)        = 91209
TEST(LgcvParameters, MatchEstimateForDefaultConfig) {
  ModelConfig config;
  mlg_stereo::LocalGlobalCostVolume m(config);
  EXPECT_EQ(count(*m->local_volume) + count(*m->initial_disparity), 428992);
  EXPECT_EQ(count(*m->global_volume), 9627632);
  EXPECT_EQ(count(*m->upsampler), 91209);
  EXPECT_EQ(count(*m), 428992 + 9627632 + 91209);
}

ModelConfig tiny_config() {
  ModelConfig c;
  c.groups = 2;
  c.feature_dim = 8;
  c.embed_dim = 8;
  c.latent_tokens = 3;
  c.latent_dim = 8;
  c.attention_heads = 2;
  c.mlp_ratio = 2;
  c.context_dim = 4;
  c.lsa_window = 4;
  c.gsa_ratio = 4;
  c.num_bab = 2;
  return c;
}

TEST(LgcvGlobalCostVolume, ChunkedEqualsUnchunked) {
  torch::NoGradGuard guard;
  torch::manual_seed(31);
  const auto config = tiny_config();
  mlg_stereo::GlobalCostVolume m(config);
  lgcv_test::randomize_parameters(*m, 0.3);
  auto gapc = torch::randn({2, 2, 16, 8, 16});  // B x G x W x H x W
  auto left = torch::randn({2, 8, 8, 16});
  const auto whole = m->forward(gapc, left, 1 << 20);
  ASSERT_EQ(whole.sizes(), (std::vector<int64_t>{2 * 8 * 16, 3, 8}));
  for (int64_t chunk : {1, 7, 100, 128, 129}) {
    EXPECT_TRUE(torch::allclose(m->forward(gapc, left, chunk), whole, 1e-5, 1e-5)) << "chunk " << chunk;
  }
  // Pixel p of S0 is the compression of GAPC[b, :, :, y, x] alone.
  const auto s0 = m->compress(gapc, 5);
  auto single = m->latent_encoder->forward(m->patch_embedding->forward(gapc[1].select(2, 3).select(2, 7).unsqueeze(0)));
  EXPECT_TRUE(torch::allclose(s0[128 + 3 * 16 + 7], single[0], 1e-5, 1e-5));
}

TEST(LgcvModule, ForwardShapesAndUpsampling) {
  torch::NoGradGuard guard;
  torch::manual_seed(32);
  const auto config = tiny_config();
  mlg_stereo::LocalGlobalCostVolume m(config);
  m->eval();
  std::vector<torch::Tensor> left, right;
  for (int64_t s = 1; s <= 8; s *= 2) {
    left.push_back(torch::randn({1, 8, 8 / s, 16 / s}));
    right.push_back(torch::randn({1, 8, 8 / s, 16 / s}));
  }
  const auto out = m->forward(left, right, 8);
  EXPECT_EQ(out.geometry_volume.sizes(), (std::vector<int64_t>{1, 2, 8, 8, 16}));
  EXPECT_EQ(out.initial_disparity.sizes(), (std::vector<int64_t>{1, 1, 8, 16}));
  EXPECT_EQ(out.global_cost_volume.sizes(), (std::vector<int64_t>{128, 3, 8}));
  ASSERT_EQ(out.combined.geometry.size(), 2u);
  EXPECT_EQ(out.combined.geometry[1].sizes(), (std::vector<int64_t>{1, 2, 4, 8, 16}));
  EXPECT_EQ(out.combined.all_pairs[1].sizes(), (std::vector<int64_t>{1, 8, 16, 8}));
  EXPECT_GE(out.initial_disparity.min().item<double>(), 0.0);
  EXPECT_LE(out.initial_disparity.max().item<double>(), 7.0);
  const auto lookup = mlg_stereo::lookup_combined_volume(out.combined, out.initial_disparity, config.radius);
  EXPECT_EQ(lookup.size(1), config.lookup_channels());
  const auto full = m->upsample_initial(out.initial_disparity, left[0], torch::randn({1, 32, 16, 32}));
  EXPECT_EQ(full.sizes(), (std::vector<int64_t>{1, 1, 32, 64}));
  // Convex weights: the upsampled disparity stays within 4x the range of d0.
  EXPECT_LE(full.max().item<double>(), 4.0 * out.initial_disparity.max().item<double>() + 1e-4);
  EXPECT_THROW(m->forward(left, right, 12), c10::Error);  // not a multiple of 8
  EXPECT_THROW(m->forward(left, right, 24), c10::Error);  // more than W4
}

TEST(LgcvModule, CheckpointKeys) {
  mlg_stereo::LocalGlobalCostVolume m(ModelConfig{});
  const auto params = m->named_parameters();
  for (const char* key : {"local_volume.corr_stem.conv.weight", "local_volume.corr_stem.bn.weight",
                          "local_volume.feature_att.reduce.weight", "local_volume.feature_att.project.bias",
                          "local_volume.hourglass.conv1.0.conv.weight", "local_volume.hourglass.conv3_up.bn.bias",
                          "local_volume.hourglass.conv1_up.conv.weight", "local_volume.hourglass.agg_1.2.conv.weight",
                          "local_volume.hourglass.feature_att_up_8.project.weight", "initial_disparity.classifier.weight",
                          "upsampler.spx_4.conv1.weight", "upsampler.spx_2_up.weight", "upsampler.spx_2_conv.weight",
                          "upsampler.spx.bias", "global_volume.patch_embedding.proj.4.weight",
                          "global_volume.patch_embedding.ffn_coord.2.bias", "global_volume.patch_embedding.norm.weight",
                          "global_volume.latent_encoder.latents", "global_volume.latent_encoder.ffn.fc2.weight",
                          "global_volume.blocks.2.disparity_attention.q.weight",
                          "global_volume.blocks.0.local_attention.context_proj.weight",
                          "global_volume.blocks.1.global_attention.sr_key.weight",
                          "global_volume.blocks.1.global_attention.norm.bias",
                          "global_volume.blocks.0.global_attention.mlp.fc1.weight"}) {
    EXPECT_TRUE(params.contains(key)) << key;
  }
  EXPECT_TRUE(m->named_buffers().contains("local_volume.corr_stem.bn.running_mean"));
  EXPECT_FALSE(params.contains("local_volume.hourglass.conv1_up.bn.weight"));  // last deconv: no BN
}

TEST(InitialDisparity, ConfidenceIsTheMassNearTheEstimate) {
  // Two pixels over 8 bins: one sharp peak at bin 5, one spread evenly.
  auto prob = torch::zeros({1, 8, 1, 2});
  prob[0][5][0][0] = 1.0;
  prob.select(3, 1).fill_(1.0 / 8);
  const auto at = [&](double d0, double d1) {
    return mlg_stereo::disparity_confidence(prob, torch::tensor({d0, d1}).view({1, 1, 1, 2}));
  };
  auto c = at(5.2, 5.2);
  EXPECT_NEAR(c[0][0][0][0].item<double>(), 1.0, 1e-6);
  EXPECT_NEAR(c[0][0][0][1].item<double>(), 3.0 / 8, 1e-6);  // bins 4, 5, 6 lie within 1.5 of 5.2
  c = at(1.0, 0.0);
  EXPECT_NEAR(c[0][0][0][0].item<double>(), 0.0, 1e-6);      // the estimate left the peak
  EXPECT_NEAR(c[0][0][0][1].item<double>(), 2.0 / 8, 1e-6);  // bins 0 and 1
  EXPECT_THROW(mlg_stereo::disparity_confidence(prob, torch::zeros({1, 1, 2, 2})), c10::Error);
}

}  // namespace
