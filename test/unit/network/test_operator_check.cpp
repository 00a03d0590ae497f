// The start-up check of libtorch's operators (operator_check.hpp): its own fallback kernel against a brute-force
// sum, a wrong operator injected into the network's table and routed around, the oneDNN switch, and this CPU's
// real findings (on Debian 13's libtorch 2.6 on an AVX-512 CPU some are wrong: their routes must be right).
#include <gtest/gtest.h>

#include <ATen/Context.h>

#include <array>
#include <iostream>

#include "mlg_stereo/network/basic_conv3d.hpp"
#include "mlg_stereo/network/ops/attention_ops.hpp"
#include "mlg_stereo/network/ops/linear_layer.hpp"
#include "mlg_stereo/network/ops/operator_check.hpp"

namespace mlg_stereo {
namespace {

// conv_transpose3d by its definition: every input sample adds its kernel-weighted copy at stride s, less p.
torch::Tensor brute_force_transposed_conv3d(const torch::Tensor& x, const torch::Tensor& w, int64_t s, int64_t p) {
  const int64_t k = w.size(2);
  std::vector<int64_t> out_size{x.size(0), w.size(1)};
  for (int i = 2; i < 5; ++i) out_size.push_back((x.size(i) - 1) * s - 2 * p + k);
  auto out = torch::zeros(out_size, torch::kDouble);
  auto o = out.accessor<double, 5>();
  const auto xd = x.to(torch::kDouble), wd = w.to(torch::kDouble);
  auto xa = xd.accessor<double, 5>();
  auto wa = wd.accessor<double, 5>();
  for (int64_t n = 0; n < x.size(0); ++n)
    for (int64_t ci = 0; ci < x.size(1); ++ci)
      for (int64_t co = 0; co < w.size(1); ++co)
        for (int64_t d = 0; d < x.size(2); ++d)
          for (int64_t h = 0; h < x.size(3); ++h)
            for (int64_t v = 0; v < x.size(4); ++v)
              for (int64_t a = 0; a < k; ++a)
                for (int64_t b = 0; b < k; ++b)
                  for (int64_t c = 0; c < k; ++c) {
                    const int64_t od = d * s - p + a, oh = h * s - p + b, ow = v * s - p + c;
                    if (od < 0 || oh < 0 || ow < 0 || od >= out_size[2] || oh >= out_size[3] || ow >= out_size[4]) continue;
                    o[n][co][od][oh][ow] += xa[n][ci][d][h][v] * wa[ci][co][a][b][c];
                  }
  return out;
}

double max_relative(const torch::Tensor& a, const torch::Tensor& truth) {
  const auto t = truth.detach().to(torch::kDouble);
  return ((a.detach().to(torch::kDouble) - t).abs().max() / t.abs().max()).item<double>();
}

// Puts one operator of the network's table back (and rechecks) when the test ends, whatever it asserted.
class InjectedFault {
 public:
  explicit InjectedFault(CheckedOperators faulty) : saved_(network_operators()) { network_operators() = std::move(faulty); }
  ~InjectedFault() {
    network_operators() = saved_;
    recheck_operators();
  }
  InjectedFault(const InjectedFault&) = delete;
  InjectedFault& operator=(const InjectedFault&) = delete;

 private:
  CheckedOperators saved_;
};

OperatorFinding find(const OperatorReport& r, const std::string& name) {
  for (const auto& f : r.findings) {
    if (f.name == name) return f;
  }
  throw std::runtime_error("no finding " + name);
}

TEST(OperatorCheck, TransposedConvByConvolutionEqualsBruteForceWithGradients) {
  torch::manual_seed(3);
  for (auto [k, s, p] : std::vector<std::array<int64_t, 3>>{{3, 2, 1}, {4, 2, 1}, {3, 1, 1}, {2, 2, 0}, {3, 3, 2}}) {
    auto x = torch::randn({2, 3, 2, 3, 4}, torch::kDouble).requires_grad_();
    auto w = torch::randn({3, 2, k, k, k}, torch::kDouble).requires_grad_();
    const auto ours = transposed_conv3d_by_convolution(x, w, s, p);
    const auto truth = brute_force_transposed_conv3d(x.detach(), w.detach(), s, p);
    ASSERT_EQ(ours.sizes(), truth.sizes()) << k << s << p;
    EXPECT_LT(max_relative(ours, truth), 1e-12) << "k " << k << " s " << s << " p " << p;
    // Gradients against libtorch's float64 transposed convolution (float64 never reaches oneDNN).
    const auto lib = torch::conv_transpose3d(x, w, {}, s, p);
    const auto r = torch::randn(truth.sizes(), torch::kDouble);
    const auto g = torch::autograd::grad({(ours * r).sum()}, {x, w});
    const auto g_lib = torch::autograd::grad({(lib * r).sum()}, {x, w});
    EXPECT_LT(max_relative(g[0], g_lib[0]), 1e-12);
    EXPECT_LT(max_relative(g[1], g_lib[1]), 1e-12);
  }
  EXPECT_THROW(transposed_conv3d_by_convolution(torch::zeros({1, 2, 2, 2, 2}), torch::zeros({2, 2, 3, 3, 3}), 2, 3),
               c10::Error);
}

// A wrong operator in the network's table: the layer computes garbage until the check finds it, then its route
// gives the right result; the fault removed, the route is the real operator's again. (Where libtorch's own
// operator is wrong on this CPU, its route is already the fallback before the injection.)
TEST(OperatorCheck, InjectedWrongTransposedConvIsFoundAndRoutedAround) {
  BasicConv3dOptions o;
  o.in_channels = 4, o.out_channels = 3, o.kernel = 3, o.stride = 2, o.padding = 1, o.transposed = true;
  o.norm_and_activation = false;  // k3 s2 p1: not the doubling kernel's case, so libtorch's operator by default
  BasicConv3d layer(o);
  torch::NoGradGuard no_grad;
  const auto x = torch::randn({1, 4, 3, 4, 5});
  const auto truth = brute_force_transposed_conv3d(x, layer->deconv->weight, 2, 1);
  ASSERT_LT(max_relative(layer->forward(x), truth), 1e-5);
  const bool libtorch_right = operator_routes().libtorch_transposed_conv3d;

  auto faulty = network_operators();
  const auto right = faulty.transposed_conv3d;
  faulty.transposed_conv3d = [right](const torch::Tensor& a, const torch::Tensor& w, const torch::Tensor& b,
                                     int64_t s, int64_t p) { return right(a, w, b, s, p) * 1.2; };  // 20 % off
  {
    InjectedFault fault(faulty);
    if (libtorch_right) {
      EXPECT_GT(max_relative(layer->forward(x), truth), 0.1) << "the injected operator is in use";
    }
    const auto report = recheck_operators();
    const auto f = find(report, "conv_transpose3d");
    EXPECT_FALSE(f.right);
    if (libtorch_right) {
      EXPECT_NEAR(f.relative_error, 0.2, 0.01);
    }
    EXPECT_EQ(f.route, "own kernel");
    EXPECT_LT(f.route_error, kOperatorTolerance);
    EXPECT_FALSE(operator_routes().libtorch_transposed_conv3d);
    EXPECT_NE(report.summary().find("conv_transpose3d wrong"), std::string::npos) << report.summary();
    EXPECT_LT(max_relative(layer->forward(x), truth), 1e-5) << "the fallback is taken";
  }
  EXPECT_EQ(operator_routes().libtorch_transposed_conv3d, libtorch_right) << "the fault removed, as before";
}

// The same for the inference conv3d, the linear layers' 1x1-convolution route and the attention kernels.
TEST(OperatorCheck, InjectedWrongInferenceOperatorsAreRoutedAround) {
  torch::manual_seed(5);
  auto faulty = network_operators();
  const auto conv3d = faulty.conv3d;
  const auto pointwise = faulty.pointwise;
  const auto attention = faulty.attention;
  faulty.conv3d = [conv3d](const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b, int64_t s,
                           int64_t p) { return conv3d(x, w, b, s, p) + 1.0; };
  faulty.pointwise = [pointwise](const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
    return pointwise(x, w, b).neg();
  };
  faulty.attention = [attention](const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
    return attention(q, k, v) * 0.5;
  };
  const auto x = torch::randn({1, 6, 5, 9, 11}), w = torch::randn({4, 6, 3, 3, 3});
  torch::nn::Linear linear(16, 8);
  const auto rows = torch::randn({kLinearConvolutionRows + 3, 16});
  const auto q = torch::randn({1, 2, 40, 8}), k = torch::randn({1, 2, 40, 8}), v = torch::randn({1, 2, 40, 8});
  torch::Tensor conv_truth, linear_truth, attention_truth;
  {
    torch::NoGradGuard no_grad;
    conv_truth = torch::conv3d(x.to(torch::kDouble), w.to(torch::kDouble), {}, 1, 1);
    linear_truth = torch::nn::functional::linear(rows.to(torch::kDouble), linear->weight.to(torch::kDouble),
                                                 linear->bias.to(torch::kDouble));
    attention_truth = attention_in_blocks(q.to(torch::kDouble), k.to(torch::kDouble), v.to(torch::kDouble));
  }
  InjectedFault fault(faulty);
  const auto report = recheck_operators();
  for (const char* name : {"conv3d", "1x1 convolution of linear layers", "attention"}) {
    const auto f = find(report, name);
    EXPECT_FALSE(f.right) << name;
    EXPECT_LT(f.route_error, kOperatorTolerance) << name;
  }
  const auto routes = operator_routes();
  EXPECT_FALSE(routes.direct_onednn_conv3d);
  EXPECT_FALSE(routes.pointwise_convolution);
  EXPECT_FALSE(routes.attention_kernels);
  torch::InferenceMode inference;
  EXPECT_LT(max_relative(fast_conv3d(x, w, {}, 1, 1), conv_truth), 1e-5);
  EXPECT_LT(max_relative(apply_linear(linear, rows), linear_truth), 1e-5);
  EXPECT_LT(max_relative(scaled_dot_product(q, k, v), attention_truth), 1e-5);
}

// Wrong convolution gradients send training through libtorch without oneDNN; the switch nests and restores.
TEST(OperatorCheck, WrongGradientsTurnOneDnnOffForTraining) {
  const bool libtorch_right = operator_routes().onednn_in_training;
  auto faulty = network_operators();
  const auto trained = faulty.trained_conv;
  faulty.trained_conv = [trained](const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b, int64_t s,
                                  int64_t p) { return trained(x * 1.1, w, b, s, p); };  // input gradient 10 % off
  {
    InjectedFault fault(faulty);
    const auto report = recheck_operators();
    const auto f = find(report, "convolution gradients");
    EXPECT_FALSE(f.right);
    EXPECT_EQ(f.route, "oneDNN off in training");
    EXPECT_LT(f.route_error, kOperatorTolerance);
    EXPECT_FALSE(operator_routes().onednn_in_training);
  }
  EXPECT_EQ(operator_routes().onednn_in_training, libtorch_right);

  const bool before = at::globalContext().userEnabledMkldnn();
  {
    WithoutOneDnn outer;
    EXPECT_FALSE(at::globalContext().userEnabledMkldnn());
    {
      WithoutOneDnn inner;
      WithoutOneDnn inactive(false);
    }
    EXPECT_FALSE(at::globalContext().userEnabledMkldnn()) << "the inner guard must not turn it back on";
  }
  EXPECT_EQ(at::globalContext().userEnabledMkldnn(), before);
}

// This CPU and libtorch as they are: every finding's route is right; a transposed layer outside the doubling
// kernel, and a convolution's gradients in training (batch 2, where libtorch 2.6's oneDNN goes wrong on
// AVX-512), equal their float64 truths through the routes the network and the trainer take.
TEST(OperatorCheck, ThisCpusOperatorsAreRightOrRoutedAround) {
  const auto report = recheck_operators();
  std::cout << "operators on this CPU: " << report.summary() << "\n";
  ASSERT_EQ(report.findings.size(), 5u);
  for (const auto& f : report.findings) {
    std::cout << "  " << f.name << ": " << f.relative_error << " -> " << f.route << " " << f.route_error << "\n";
    EXPECT_LT(f.route_error, kOperatorTolerance) << f.name << " (route " << f.route << ")";
  }
  torch::manual_seed(9);
  BasicConv3dOptions o;
  o.in_channels = 4, o.out_channels = 2, o.kernel = 3, o.stride = 2, o.padding = 1, o.transposed = true;
  o.norm_and_activation = false;
  BasicConv3d layer(o);
  for (const auto& size : std::vector<std::vector<int64_t>>{{1, 4, 2, 3, 4}, {1, 4, 6, 12, 16}}) {
    torch::NoGradGuard no_grad;
    const auto small = torch::randn(size);
    EXPECT_LT(max_relative(layer->forward(small), brute_force_transposed_conv3d(small, layer->deconv->weight, 2, 1)), 1e-5);
  }
  auto x = torch::randn({2, 8, 6, 8, 16}).requires_grad_();
  auto w = torch::randn({8, 8, 3, 3, 3}).requires_grad_();
  auto x64 = x.detach().to(torch::kDouble).requires_grad_(), w64 = w.detach().to(torch::kDouble).requires_grad_();
  const auto r = torch::randn({2, 8, 6, 8, 16}, torch::kDouble);
  std::vector<torch::Tensor> g;
  {
    WithoutOneDnn native(!operator_routes().onednn_in_training);
    g = torch::autograd::grad({(torch::conv3d(x, w, {}, 1, 1) * r.to(torch::kFloat)).sum()}, {x, w});
  }
  const auto g64 = torch::autograd::grad({(torch::conv3d(x64, w64, {}, 1, 1) * r).sum()}, {x64, w64});
  EXPECT_LT(max_relative(g[0], g64[0]), 1e-4);
  EXPECT_LT(max_relative(g[1], g64[1]), 1e-4);
}

}  // namespace
}  // namespace mlg_stereo
