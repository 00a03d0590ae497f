// Loop-based reference maths for the LGCV tests: everything on float64 tensors, one scalar at a time.
#pragma once

#include <cmath>
#include <vector>

#include <torch/torch.h>

namespace lgcv_test {

// Overwrites every parameter with N(0, scale^2) values, so norms and biases are not at their defaults.
inline void randomize_parameters(torch::nn::Module& module, double scale = 0.5) {
  torch::NoGradGuard guard;
  for (auto& p : module.parameters()) p.copy_(torch::randn_like(p) * scale);
}

// PE1D(p, n): [sin(p w_j)]_{j<n/2} ++ [cos(p w_j)]_{j<n/2}, w_j = 10000^(-2j/n).
inline std::vector<double> pe1d(double p, int64_t n) {
  std::vector<double> out(static_cast<size_t>(n));
  for (int64_t j = 0; j < n / 2; ++j) {
    const double w = std::pow(10000.0, -2.0 * static_cast<double>(j) / static_cast<double>(n));
    out[static_cast<size_t>(j)] = std::sin(p * w);
    out[static_cast<size_t>(j + n / 2)] = std::cos(p * w);
  }
  return out;
}

// PE2D(x, y, n) = [PE1D(x, n/2) ++ PE1D(y, n/2)] as a 1-D float64 tensor.
inline torch::Tensor pe2d(double x, double y, int64_t n) {
  auto a = pe1d(x, n / 2), b = pe1d(y, n / 2);
  a.insert(a.end(), b.begin(), b.end());
  return torch::tensor(a, torch::kFloat64);
}

inline torch::Tensor pe1d_tensor(double p, int64_t n) { return torch::tensor(pe1d(p, n), torch::kFloat64); }

// y = W x + b for one vector.
inline torch::Tensor affine(const torch::nn::Linear& linear, const torch::Tensor& x) {
  auto w = linear->weight.accessor<double, 2>();
  auto xa = x.accessor<double, 1>();
  auto out = torch::zeros({w.size(0)}, torch::kFloat64);
  auto oa = out.accessor<double, 1>();
  for (int64_t o = 0; o < w.size(0); ++o) {
    double s = linear->bias.defined() ? linear->bias[o].item<double>() : 0.0;
    for (int64_t i = 0; i < w.size(1); ++i) s += w[o][i] * xa[i];
    oa[o] = s;
  }
  return out;
}

// LayerNorm of one vector with the module's gain and bias (eps 1e-5).
inline torch::Tensor layer_norm(const torch::nn::LayerNorm& norm, const torch::Tensor& x) {
  auto xa = x.accessor<double, 1>();
  const auto n = x.size(0);
  double mean = 0.0, var = 0.0;
  for (int64_t i = 0; i < n; ++i) mean += xa[i];
  mean /= static_cast<double>(n);
  for (int64_t i = 0; i < n; ++i) var += (xa[i] - mean) * (xa[i] - mean);
  var /= static_cast<double>(n);
  auto out = torch::zeros({n}, torch::kFloat64);
  for (int64_t i = 0; i < n; ++i) {
    out[i] = (xa[i] - mean) / std::sqrt(var + 1e-5) * norm->weight[i].item<double>() + norm->bias[i].item<double>();
  }
  return out;
}

// fc2(GELU(fc1(x))) for one vector, GELU exact.
template <typename FeedForwardPtr>
torch::Tensor feed_forward(const FeedForwardPtr& ffn, const torch::Tensor& x) {
  auto h = affine(ffn->fc1, x);
  auto ha = h.template accessor<double, 1>();
  for (int64_t i = 0; i < h.size(0); ++i) ha[i] = 0.5 * ha[i] * (1.0 + std::erf(ha[i] / std::sqrt(2.0)));
  return affine(ffn->fc2, h);
}

// Multi-head attention with explicit loops. q: Lq x (h*d), k: Lk x (h*d), v: Lk x (h*dv) -> Lq x (h*dv).
inline torch::Tensor naive_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                     int64_t heads) {
  const auto lq = q.size(0), lk = k.size(0), d = q.size(1) / heads, dv = v.size(1) / heads;
  auto qa = q.accessor<double, 2>();
  auto ka = k.accessor<double, 2>();
  auto va = v.accessor<double, 2>();
  auto out = torch::zeros({lq, heads * dv}, torch::kFloat64);
  auto oa = out.accessor<double, 2>();
  std::vector<double> weight(static_cast<size_t>(lk));
  for (int64_t h = 0; h < heads; ++h) {
    for (int64_t i = 0; i < lq; ++i) {
      double peak = -1e300, total = 0.0;
      for (int64_t j = 0; j < lk; ++j) {
        double s = 0.0;
        for (int64_t c = 0; c < d; ++c) s += qa[i][h * d + c] * ka[j][h * d + c];
        weight[static_cast<size_t>(j)] = s / std::sqrt(static_cast<double>(d));
        peak = std::max(peak, weight[static_cast<size_t>(j)]);
      }
      for (auto& w : weight) total += (w = std::exp(w - peak));
      for (int64_t j = 0; j < lk; ++j) {
        for (int64_t c = 0; c < dv; ++c) oa[i][h * dv + c] += weight[static_cast<size_t>(j)] / total * va[j][h * dv + c];
      }
    }
  }
  return out;
}

// Stacks the rows produced by f(i) for i in [0, n) into an n x D tensor.
template <typename F>
torch::Tensor stack_rows(int64_t n, F f) {
  std::vector<torch::Tensor> rows;
  for (int64_t i = 0; i < n; ++i) rows.push_back(f(i));
  return torch::stack(rows);
}

}  // namespace lgcv_test
