// The blocked attention of libtorch 1.13 builds against a loop over the formula, whichever way it splits the
// work, with gradients; the fused CPU kernel against the same loop; the size-keyed constant cache.
#include <gtest/gtest.h>

#include "lgcv_test_reference.hpp"
#include "mlg_stereo/network/ops/attention_ops.hpp"
#include "mlg_stereo/network/constant_cache.hpp"
#include "mlg_stereo/network/ops/cpu_attention_kernel.hpp"

namespace {

using mlg_stereo::attention_in_blocks;

// q, k, v: N x heads x L x d, one naive_attention per (item, head).
torch::Tensor loop_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  auto out = torch::empty({q.size(0), q.size(1), q.size(2), v.size(3)}, torch::kFloat64);
  for (int64_t n = 0; n < q.size(0); ++n) {
    for (int64_t h = 0; h < q.size(1); ++h) {
      out[n][h] = lgcv_test::naive_attention(q[n][h].contiguous(), k[n][h].contiguous(), v[n][h].contiguous(), 1);
    }
  }
  return out;
}

TEST(AttentionOps, BlocksOfAnySizeMatchTheFormula) {
  torch::manual_seed(3);
  auto q = torch::randn({3, 2, 7, 4}, torch::kFloat64), k = torch::randn({3, 2, 5, 4}, torch::kFloat64);
  auto v = torch::randn({3, 2, 5, 6}, torch::kFloat64);
  const auto truth = loop_attention(q, k, v);
  // 210 logits in all: one block; whole items (70 each); several items' worth; single query rows; less than a row.
  for (int64_t limit : {int64_t{1} << 20, int64_t{70}, int64_t{150}, int64_t{10}, int64_t{3}}) {
    auto out = attention_in_blocks(q, k, v, limit);
    ASSERT_EQ(out.sizes(), truth.sizes()) << limit;
    EXPECT_TRUE(torch::allclose(out, truth, 1e-12, 1e-12)) << "max_logits " << limit;
  }
}

TEST(AttentionOps, BlockedGradientsEqualUnblocked) {
  torch::manual_seed(4);
  auto make = [](std::vector<int64_t> s) { return torch::randn(s, torch::kFloat64).requires_grad_(); };
  auto q = make({2, 3, 9, 4}), k = make({2, 3, 6, 4}), v = make({2, 3, 6, 4});
  auto weights = torch::randn({2, 3, 9, 4}, torch::kFloat64);
  auto grads = [&](int64_t limit) {
    auto g = torch::autograd::grad({(attention_in_blocks(q, k, v, limit) * weights).sum()}, {q, k, v});
    return torch::cat({g[0].flatten(), g[1].flatten(), g[2].flatten()});
  };
  EXPECT_TRUE(torch::allclose(grads(5), grads(int64_t{1} << 20), 1e-12, 1e-12));
}

TEST(AttentionOps, SharedQueriesMatchExpandedQueriesWithGradients) {
  torch::manual_seed(5);
  const int64_t l = 3, n = 7, t = 5, heads = 2;
  auto q = torch::randn({l, heads * 4}, torch::kFloat64).requires_grad_();
  auto k = torch::randn({n, t, heads * 4}, torch::kFloat64).requires_grad_();
  auto v = torch::randn({n, t, heads * 3}, torch::kFloat64).requires_grad_();
  auto weights = torch::randn({n, l, heads * 3}, torch::kFloat64);
  auto truth = torch::empty({n, l, heads * 3}, torch::kFloat64);
  for (int64_t i = 0; i < n; ++i) truth[i] = lgcv_test::naive_attention(q.detach(), k[i].detach(), v[i].detach(), heads);
  auto grads = [&](const torch::Tensor& out) {
    auto g = torch::autograd::grad({(out * weights).sum()}, {q, k, v});
    return torch::cat({g[0].flatten(), g[1].flatten(), g[2].flatten()});
  };
  const auto expanded = mlg_stereo::multi_head_attention(q.unsqueeze(0).expand({n, -1, -1}), k, v, heads);
  EXPECT_TRUE(torch::allclose(expanded.detach(), truth, 1e-12, 1e-12));
  const auto expanded_grads = grads(expanded);
  for (int64_t block : {int64_t{1} << 20, int64_t{180}, int64_t{1}}) {  // all items at once, 2 items, 1 item
    auto out = mlg_stereo::shared_query_attention_in_blocks(q, k, v, heads, block);
    EXPECT_TRUE(torch::allclose(out.detach(), truth, 1e-12, 1e-12)) << block;
    EXPECT_TRUE(torch::allclose(grads(out), expanded_grads, 1e-12, 1e-12)) << block;
  }
}

// Key counts around the 8-lane width (padding), one key, several items, large logits (the max subtraction),
// every supported head width; in float64 truth, compared in float32.
TEST(AttentionOps, FusedCpuKernelMatchesTheFormula) {
  torch::InferenceMode inference;
  auto probe = torch::zeros({1, 1, 1, 8});
  if (!mlg_stereo::fused_cpu_attention_applies(probe, probe, probe)) {
    GTEST_SKIP() << "this CPU or build has no AVX2/FMA: the fused kernel is not used here";
  }
  torch::manual_seed(5);
  // Both vector widths where the CPU has AVX-512 (16 keys a register, masked tails of 1..16 keys), else AVX2.
  for (bool avx512 : {true, false}) {
    mlg_stereo::detail::allow_avx512_attention(avx512);
    for (int64_t d : {8, 16, 32}) {
      for (int64_t lk : {1, 7, 8, 13, 16, 17, 300}) {
        for (double magnitude : {1.0, 12.0}) {
          auto q = torch::randn({3, 2, 70, d}, torch::kFloat64) * magnitude;
          auto k = torch::randn({3, 2, lk, d}, torch::kFloat64), v = torch::randn({3, 2, lk, d}, torch::kFloat64);
          const auto truth = loop_attention(q, k, v);
          auto out = mlg_stereo::fused_cpu_attention(q.to(torch::kFloat), k.to(torch::kFloat), v.to(torch::kFloat));
          ASSERT_EQ(out.sizes(), truth.sizes());
          const double err = (out.to(torch::kFloat64) - truth).abs().max().item<double>();
          EXPECT_LT(err, 2e-5) << "d " << d << ", keys " << lk << ", logit scale " << magnitude << ", AVX-512 allowed "
                               << avx512;
        }
      }
    }
  }
  mlg_stereo::detail::allow_avx512_attention(true);
  // Layouts read through strides: heads split by a transpose (as multi_head_attention passes them), a query
  // broadcast over the items (stride 0, as the latent cross-attention), a column-major last dimension (copied).
  auto q = torch::randn({2, 40, 4, 8}).transpose(1, 2), k = torch::randn({2, 30, 4, 8}).transpose(1, 2);
  auto v = torch::randn({2, 30, 4, 8}).transpose(1, 2);
  auto out = mlg_stereo::fused_cpu_attention(q, k, v);
  EXPECT_TRUE(torch::allclose(out, attention_in_blocks(q, k, v), 1e-5, 1e-5));
  EXPECT_TRUE(out.transpose(1, 2).is_contiguous()) << "merging the heads must be a view";
  auto shared = torch::randn({1, 4, 40, 8}).expand({2, 4, 40, 8});
  EXPECT_TRUE(torch::allclose(mlg_stereo::fused_cpu_attention(shared, k, v), attention_in_blocks(shared, k, v), 1e-5, 1e-5));
  auto column = torch::randn({2, 4, 8, 30}).transpose(2, 3);
  EXPECT_TRUE(torch::allclose(mlg_stereo::fused_cpu_attention(q, column, v), attention_in_blocks(q, column, v), 1e-5, 1e-5));
  // The latent cross-attention's entry point takes the kernel under inference and equals its blocked form.
  auto lq = torch::randn({4, 32}), lk = torch::randn({50, 20, 32}), lv = torch::randn({50, 20, 32});
  EXPECT_TRUE(torch::allclose(mlg_stereo::shared_query_attention(lq, lk, lv, 4),
                              mlg_stereo::shared_query_attention_in_blocks(lq, lk, lv, 4), 1e-5, 1e-5));
}

TEST(AttentionOps, FusedCpuKernelLeavesTrainingAndOtherShapesToTheUnfusedPath) {
  auto q = torch::randn({1, 2, 5, 8}), k = torch::randn({1, 2, 6, 8});
  EXPECT_FALSE(mlg_stereo::fused_cpu_attention_applies(q.clone().requires_grad_(), k, k)) << "no backward";
  EXPECT_FALSE(mlg_stereo::fused_cpu_attention_applies(q.to(torch::kFloat64), k, k)) << "float32 only";
  auto q12 = torch::randn({1, 2, 5, 12}), k12 = torch::randn({1, 2, 6, 12});
  EXPECT_FALSE(mlg_stereo::fused_cpu_attention_applies(q12, k12, k12)) << "head width 12 is not compiled";
  EXPECT_FALSE(mlg_stereo::fused_cpu_attention_applies(q, k, torch::randn({1, 2, 6, 16}))) << "dv != d";
  EXPECT_THROW(mlg_stereo::fused_cpu_attention(q12, k12, k12), c10::Error);
}

// One query per item (head width 4: not the fused kernel's), with gradients, against the loop.
TEST(AttentionOps, SingleQueryPerItemMatchesTheFormula) {
  torch::manual_seed(6);
  auto q = torch::randn({50, 4, 1, 4}, torch::kFloat64).requires_grad_(), k = torch::randn({50, 4, 4, 4}, torch::kFloat64);
  auto v = torch::randn({50, 4, 4, 4}, torch::kFloat64);
  auto out = mlg_stereo::scaled_dot_product(q, k, v);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{50, 4, 1, 4}));
  EXPECT_TRUE(torch::allclose(out, loop_attention(q.detach(), k, v), 1e-12, 1e-12));
  auto g = torch::autograd::grad({out.sum()}, {q});
  auto g_blocks = torch::autograd::grad({attention_in_blocks(q, k, v).sum()}, {q});
  EXPECT_TRUE(torch::allclose(g[0], g_blocks[0], 1e-12, 1e-12));
}

TEST(AttentionOps, SingleQueryCpuKernelMatchesTheFormula) {
  torch::manual_seed(7);
  // Head widths 4 (the guidance's) and 5 with 4 and 9 keys; heads split from merged rows (strided).
  for (auto [d, lk] : std::vector<std::pair<int64_t, int64_t>>{{4, 4}, {5, 9}}) {
    auto merged_k = torch::randn({30, lk, 3 * d}), merged_v = torch::randn({30, lk, 3 * d});
    auto q = torch::randn({30, 3, 1, d});
    auto k = merged_k.view({30, lk, 3, d}).transpose(1, 2), v = merged_v.view({30, lk, 3, d}).transpose(1, 2);
    torch::InferenceMode inference;
    ASSERT_TRUE(mlg_stereo::single_query_cpu_attention_applies(q, k, v));
    const auto out = mlg_stereo::single_query_cpu_attention(q, k, v);
    ASSERT_EQ(out.sizes(), (std::vector<int64_t>{30, 3, 1, d}));
    const auto truth = loop_attention(q.to(torch::kFloat64), k.to(torch::kFloat64), v.to(torch::kFloat64));
    EXPECT_TRUE(torch::allclose(out.to(torch::kFloat64), truth, 1e-5, 1e-6)) << d << " " << lk;
    EXPECT_TRUE(torch::allclose(mlg_stereo::scaled_dot_product(q, k, v).to(torch::kFloat64), truth, 1e-5, 1e-6));
  }
  // Not for training, more than one query, too many keys or double.
  auto q = torch::randn({2, 1, 1, 4}), k = torch::randn({2, 1, 4, 4});
  EXPECT_FALSE(mlg_stereo::single_query_cpu_attention_applies(q.clone().requires_grad_(), k, k));
  EXPECT_FALSE(mlg_stereo::single_query_cpu_attention_applies(torch::randn({2, 1, 2, 4}), k, k));
  auto many = torch::randn({2, 1, mlg_stereo::kSingleQueryMaxKeys + 1, 4});
  EXPECT_FALSE(mlg_stereo::single_query_cpu_attention_applies(q, many, many));
  EXPECT_FALSE(mlg_stereo::single_query_cpu_attention_applies(q.to(torch::kFloat64), k.to(torch::kFloat64),
                                                              k.to(torch::kFloat64)));
}

TEST(AttentionOps, ConstantCacheMakesEachSizeOnce) {
  mlg_stereo::ConstantCache cache;
  int made = 0;
  auto make = [&] { ++made; return torch::arange(4.0); };
  auto a = cache.get({2, 2}, torch::kFloat32, make);
  auto b = cache.get({2, 2}, torch::kFloat32, make);
  EXPECT_EQ(made, 1);
  EXPECT_EQ(a.data_ptr(), b.data_ptr());
  cache.get({2, 3}, torch::kFloat32, make);
  cache.get({2, 2}, torch::kFloat64, make);
  EXPECT_EQ(made, 3);
  {
    c10::InferenceMode inference;  // made under inference mode, still usable by a training pass afterwards
    cache.get({9}, torch::kFloat32, make);
  }
  auto w = torch::ones({4}).requires_grad_();
  auto loss = (w * cache.get({9}, torch::kFloat32, make)).sum();
  loss.backward();
  EXPECT_TRUE(torch::equal(w.grad(), torch::arange(4.0)));
}

}  // namespace
