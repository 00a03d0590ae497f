// The GCV's attention layers against loop implementations of the formulas in architecture.md 3.4, with the
// modules' own (randomised) weights, in float64.
#include <gtest/gtest.h>

#include "lgcv_test_reference.hpp"
#include "mlg_stereo/network/disparity_attention.hpp"
#include "mlg_stereo/network/gapc_patch_embedding.hpp"
#include "mlg_stereo/network/global_subsampled_attention.hpp"
#include "mlg_stereo/network/latent_cross_attention.hpp"
#include "mlg_stereo/network/locally_grouped_attention.hpp"

namespace {

using namespace lgcv_test;
using mlg_stereo::ModelConfig;

ModelConfig small_config() {
  ModelConfig c;
  c.groups = 2;
  c.embed_dim = 8;
  c.latent_tokens = 3;
  c.latent_dim = 8;
  c.attention_heads = 2;
  c.mlp_ratio = 2;
  c.context_dim = 4;
  c.feature_dim = 6;
  c.lsa_window = 2;
  c.gsa_ratio = 2;
  return c;
}

// The sine encodings are evaluated in float32 (positional_encoding.cpp), so layers that add them agree with
// the float64 loops to about 1e-7 only.
constexpr double kPeTolerance = 1e-6;

double max_diff(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

template <typename Module>
Module prepared(const ModelConfig& config, uint64_t seed) {
  torch::manual_seed(seed);
  Module m(config);
  randomize_parameters(*m);
  m->to(torch::kFloat64);
  return m;
}

// Token-wise application of f to x: ... x D -> ... x D'.
template <typename F>
torch::Tensor per_token(const torch::Tensor& x, F f) {
  auto flat = x.reshape({-1, x.size(-1)});
  auto out = stack_rows(flat.size(0), [&](int64_t i) { return f(flat[i].contiguous()); });
  auto shape = x.sizes().vec();
  shape.back() = out.size(1);
  return out.reshape(shape);
}

// LSA on normalised x: explicit windows, concatenation and in-window encoding.
torch::Tensor reference_lsa(mlg_stereo::LocallyGroupedAttention& m, const torch::Tensor& x, const torch::Tensor& f) {
  const auto b = x.size(0), l = x.size(1), h = x.size(2), w = x.size(3), c = x.size(4), ws = m->window;
  auto out = torch::zeros_like(x);
  for (int64_t n = 0; n < b; ++n)
    for (int64_t s = 0; s < l; ++s)
      for (int64_t wy = 0; wy < h / ws; ++wy)
        for (int64_t wx = 0; wx < w / ws; ++wx) {
          std::vector<torch::Tensor> qs, ks, vs;
          for (int64_t iy = 0; iy < ws; ++iy)
            for (int64_t ix = 0; ix < ws; ++ix) {
              auto token = x[n][s][wy * ws + iy][wx * ws + ix].contiguous();
              auto context = affine(m->context_proj, f[n][wy * ws + iy][wx * ws + ix].contiguous());
              auto qk = torch::cat({token, context}) + pe2d(static_cast<double>(ix), static_cast<double>(iy),
                                                            c + context.size(0));
              qs.push_back(affine(m->q, qk));
              ks.push_back(affine(m->k, qk));
              vs.push_back(affine(m->v, token));
            }
          auto a = naive_attention(torch::stack(qs), torch::stack(ks), torch::stack(vs), m->heads);
          for (int64_t t = 0; t < ws * ws; ++t)
            out[n][s][wy * ws + t / ws][wx * ws + t % ws] = affine(m->proj, a[t].contiguous());
        }
  return out;
}

// Strided sr x sr conv of an H x W x Din map at cell (i, j), with bias.
torch::Tensor conv_cell(const torch::nn::Conv2d& conv, const torch::Tensor& map, int64_t i, int64_t j, int64_t sr) {
  auto wt = conv->weight.accessor<double, 4>();
  auto ma = map.accessor<double, 3>();
  auto out = conv->bias.clone();
  for (int64_t o = 0; o < wt.size(0); ++o) {
    double s = 0.0;
    for (int64_t ci = 0; ci < wt.size(1); ++ci)
      for (int64_t dy = 0; dy < sr; ++dy)
        for (int64_t dx = 0; dx < sr; ++dx) s += wt[o][ci][dy][dx] * ma[i * sr + dy][j * sr + dx][ci];
    out[o] += s;
  }
  return out;
}

// GSA on normalised x: every pixel attends to the sub-sampled keys and values.
torch::Tensor reference_gsa(mlg_stereo::GlobalSubsampledAttention& m, const torch::Tensor& x, const torch::Tensor& f) {
  const auto b = x.size(0), l = x.size(1), h = x.size(2), w = x.size(3), c = x.size(4), sr = m->ratio;
  auto out = torch::zeros_like(x);
  for (int64_t n = 0; n < b; ++n) {
    auto context = per_token(f[n], [&](const torch::Tensor& t) { return affine(m->context_proj, t); });  // H x W x Cc
    for (int64_t s = 0; s < l; ++s) {
      auto xc = torch::cat({x[n][s], context}, -1).contiguous();  // H x W x (C + Cc)
      auto xs = x[n][s].contiguous();
      std::vector<torch::Tensor> qs, ks, vs;
      for (int64_t y = 0; y < h; ++y)
        for (int64_t xx = 0; xx < w; ++xx)
          qs.push_back(affine(m->q, xc[y][xx] + pe2d(static_cast<double>(xx), static_cast<double>(y), xc.size(2))));
      for (int64_t i = 0; i < h / sr; ++i)
        for (int64_t j = 0; j < w / sr; ++j) {
          auto key = layer_norm(m->norm, conv_cell(m->sr_key, xc, i, j, sr)) +
                     pe2d(static_cast<double>(j * sr), static_cast<double>(i * sr), c);
          ks.push_back(affine(m->k, key));
          vs.push_back(affine(m->v, layer_norm(m->norm, conv_cell(m->sr_value, xs, i, j, sr))));
        }
      auto a = naive_attention(torch::stack(qs), torch::stack(ks), torch::stack(vs), m->heads);
      for (int64_t p = 0; p < h * w; ++p) out[n][s][p / w][p % w] = affine(m->proj, a[p].contiguous());
    }
  }
  return out;
}

// x + attend(LN1(x)), then + MLP(LN2(.)), token by token.
template <typename Layer, typename Attend>
torch::Tensor reference_layer(Layer& m, const torch::Tensor& x, Attend attend) {
  auto y = x + attend(per_token(x, [&](const torch::Tensor& t) { return layer_norm(m->norm1, t); }));
  return y + per_token(y, [&](const torch::Tensor& t) { return feed_forward(m->mlp, layer_norm(m->norm2, t)); });
}

TEST(LgcvAttention, LocallyGroupedAttentionMatchesLoops) {
  torch::NoGradGuard guard;
  auto m = prepared<mlg_stereo::LocallyGroupedAttention>(small_config(), 21);
  auto x = torch::randn({2, 2, 4, 6, 8}, torch::kFloat64);
  auto f = torch::randn({2, 4, 6, 6}, torch::kFloat64);
  const auto attended = reference_lsa(m, x, f);
  EXPECT_LT(max_diff(m->attend(x, f), attended), kPeTolerance);
  auto expected = reference_layer(m, x, [&](const torch::Tensor& u) { return reference_lsa(m, u, f); });
  EXPECT_LT(max_diff(m->forward(x, f), expected), kPeTolerance);
  EXPECT_THROW(m->attend(torch::randn({1, 1, 3, 4, 8}, torch::kFloat64), torch::randn({1, 3, 4, 6}, torch::kFloat64)),
               c10::Error);
}

TEST(LgcvAttention, GlobalSubsampledAttentionMatchesLoopsChunkedOrNot) {
  torch::NoGradGuard guard;
  auto m = prepared<mlg_stereo::GlobalSubsampledAttention>(small_config(), 22);
  auto x = torch::randn({2, 2, 4, 6, 8}, torch::kFloat64);
  auto f = torch::randn({2, 4, 6, 6}, torch::kFloat64);
  const auto expected = reference_gsa(m, x, f);
  const auto whole = m->attend(x, f);
  EXPECT_LT(max_diff(whole, expected), kPeTolerance);
  m->max_logit_elements = 50;  // 50 / (4 sequences * 2 heads * 6 keys) -> one query row per call
  EXPECT_LT(max_diff(m->attend(x, f), whole), 1e-12);
  m->max_logit_elements = 500;  // 10 rows per call, last chunk partial (24 queries)
  EXPECT_LT(max_diff(m->attend(x, f), whole), 1e-12);
  m->max_logit_elements = int64_t{1} << 26;
  auto full = reference_layer(m, x, [&](const torch::Tensor& u) { return reference_gsa(m, u, f); });
  EXPECT_LT(max_diff(m->forward(x, f), full), kPeTolerance);
}

TEST(LgcvAttention, LatentCrossAttentionMatchesLoops) {
  torch::NoGradGuard guard;
  auto m = prepared<mlg_stereo::LatentCrossAttention>(small_config(), 23);
  auto tokens = torch::randn({3, 5, 16}, torch::kFloat64);  // N x T x 2Ce
  const auto out = m->forward(tokens);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{3, 3, 8}));
  for (int64_t n = 0; n < 3; ++n) {
    auto q = stack_rows(3, [&](int64_t i) { return affine(m->q, layer_norm(m->norm1, m->latents[i].contiguous())); });
    auto k = stack_rows(5, [&](int64_t t) { return affine(m->k, tokens[n][t].contiguous()); });
    auto v = stack_rows(5, [&](int64_t t) { return affine(m->v, tokens[n][t].contiguous()); });
    auto a = naive_attention(q, k, v, m->heads);
    for (int64_t i = 0; i < 3; ++i) {
      auto s = m->latents[i] + affine(m->proj, a[i].contiguous());
      s = s + feed_forward(m->ffn, layer_norm(m->norm2, s.contiguous()));
      EXPECT_TRUE(torch::allclose(out[n][i], s, 1e-10, 1e-10)) << n << " " << i;
    }
  }
}

TEST(LgcvAttention, DisparityAttentionMatchesLoops) {
  torch::NoGradGuard guard;
  auto m = prepared<mlg_stereo::DisparityAttention>(small_config(), 24);
  auto x = torch::randn({4, 3, 8}, torch::kFloat64);  // P x L x C
  const auto out = m->forward(x);
  for (int64_t p = 0; p < 4; ++p) {
    auto u = stack_rows(3, [&](int64_t i) { return layer_norm(m->norm1, x[p][i].contiguous()); });
    auto q = stack_rows(3, [&](int64_t i) { return affine(m->q, u[i].contiguous()); });
    auto k = stack_rows(3, [&](int64_t i) { return affine(m->k, u[i].contiguous()); });
    auto v = stack_rows(3, [&](int64_t i) { return affine(m->v, u[i].contiguous()); });
    auto a = naive_attention(q, k, v, m->heads);
    for (int64_t i = 0; i < 3; ++i) {
      auto y = x[p][i] + affine(m->proj, a[i].contiguous());
      y = y + feed_forward(m->ffn, layer_norm(m->norm2, y.contiguous()));
      EXPECT_TRUE(torch::allclose(out[p][i], y, 1e-10, 1e-10)) << p << " " << i;
    }
  }
}

TEST(LgcvAttention, PatchEmbeddingShapesAndPadding) {
  torch::NoGradGuard guard;
  auto m = prepared<mlg_stereo::GapcPatchEmbedding>(small_config(), 25);
  EXPECT_EQ(m->proj->size(), 5u);  // 3 strided convs for s_p = 8, ReLU between
  auto x = torch::randn({4, 2, 24}, torch::kFloat64);
  EXPECT_EQ(m->forward(x).sizes(), (std::vector<int64_t>{4, 3, 16}));
  // A length that is not a multiple of s_p is zero-padded, so it equals explicit zero padding.
  auto short_x = x.narrow(2, 0, 20);
  auto padded = torch::cat({short_x, torch::zeros({4, 2, 4}, torch::kFloat64)}, 2);
  EXPECT_TRUE(torch::allclose(m->forward(short_x), m->forward(padded), 1e-12, 1e-12));
  // Token t carries PE1D(8t + 4): with every conv weight zeroed, the conv output is the bias alone.
  for (auto& p : m->proj->parameters()) p.zero_();
  auto tokens = m->forward(x);
  auto token1_in = torch::cat({torch::zeros({8}, torch::kFloat64), pe1d_tensor(12.0, 8)});  // token 1
  auto ffn0 = m->ffn_coord->forward(token1_in.view({1, 16, 1})).flatten();
  EXPECT_LT(max_diff(tokens[2][1], m->norm->forward(ffn0)), kPeTolerance);
}

// The columns formulation (2-D convolutions over the GAPC's own layout) against the plain one: Conv1d per
// sequence, the sine encoding concatenated, FFN_coord as Conv1d, LayerNorm over channels.
TEST(LgcvAttention, PatchEmbeddingColumnsEqualPlainConv1d) {
  torch::NoGradGuard guard;
  auto m = prepared<mlg_stereo::GapcPatchEmbedding>(small_config(), 27);
  auto x = torch::randn({5, 2, 21}, torch::kFloat64);  // 21 disparities: padded to 24
  auto seq = torch::cat({x, torch::zeros({5, 2, 3}, torch::kFloat64)}, 2);
  auto conv = m->proj->forward(seq);  // 5 x Ce x T
  const auto t = conv.size(2), ce = conv.size(1);
  auto pe = torch::stack({pe1d_tensor(4.0, ce), pe1d_tensor(12.0, ce), pe1d_tensor(20.0, ce)}, 1);  // Ce x T
  ASSERT_EQ(t, 3);
  auto ffn = m->ffn_coord->forward(torch::cat({conv, pe.unsqueeze(0).expand({5, ce, t})}, 1));
  auto truth = m->norm->forward(ffn.transpose(1, 2));
  EXPECT_LT(max_diff(m->forward(x), truth), kPeTolerance);
  EXPECT_LT(max_diff(m->forward_columns(x.permute({1, 2, 0})), truth), kPeTolerance);
}

TEST(LgcvAttention, PatchEmbeddingStrideFromTheConfig) {
  torch::NoGradGuard guard;
  auto c = small_config();
  c.patch_stride = 4;  // two strided convs, one token per 4 disparities
  auto m = prepared<mlg_stereo::GapcPatchEmbedding>(c, 26);
  EXPECT_EQ(m->proj->size(), 3u);
  EXPECT_EQ(m->forward(torch::randn({4, 2, 24}, torch::kFloat64)).sizes(), (std::vector<int64_t>{4, 6, 16}));
}

}  // namespace
