// Global guidance against a per-pixel reference written with explicit loops (architecture.md 5.2 steps 3-4).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/global_guidance.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {
namespace {

using Vec = std::vector<double>;

ModelConfig tiny_config() {
  ModelConfig config;
  config.groups = 2;
  config.radius = 1;
  config.levels = 1;  // lookup_channels = 1 * 3 * 3 = 9
  config.query_dim = 8;
  config.attention_heads = 2;
  config.latent_dim = 6;
  config.latent_tokens = 3;
  return config;
}

// Weights of one affine map y = W x + b, with W: out x in (1x1 convs flattened).
struct Affine {
  torch::Tensor weight;
  torch::Tensor bias;
  Vec operator()(const Vec& x) const {
    auto w = weight.reshape({weight.size(0), -1}).to(torch::kDouble);
    auto b = bias.to(torch::kDouble);
    Vec y(static_cast<size_t>(w.size(0)));
    for (int64_t o = 0; o < w.size(0); ++o) {
      double s = b[o].item<double>();
      for (int64_t i = 0; i < w.size(1); ++i) s += w[o][i].item<double>() * x[static_cast<size_t>(i)];
      y[static_cast<size_t>(o)] = s;
    }
    return y;
  }
};

Vec gelu(Vec x) {
  for (auto& v : x) v = 0.5 * v * (1 + std::erf(v / std::sqrt(2.0)));
  return x;
}

Vec layer_norm(const Vec& x, const Affine& gain_bias) {
  double mean = 0, var = 0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  for (double v : x) var += (v - mean) * (v - mean);
  var /= static_cast<double>(x.size());
  Vec y(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    y[i] = (x[i] - mean) / std::sqrt(var + 1e-5) * gain_bias.weight[static_cast<int64_t>(i)].item<double>() +
           gain_bias.bias[static_cast<int64_t>(i)].item<double>();
  }
  return y;
}

Vec add(Vec a, const Vec& b) {
  for (size_t i = 0; i < a.size(); ++i) a[i] += b[i];
  return a;
}

// PE1D(d, n) = [sin(d w_j)] ++ [cos(d w_j)], w_j = 10000^(-2j/n).
Vec sine_reference(double d, size_t n) {
  Vec pe(n);
  for (size_t j = 0; j < n / 2; ++j) {
    const double omega = std::pow(10000.0, -2.0 * static_cast<double>(j) / static_cast<double>(n));
    pe[j] = std::sin(d * omega);
    pe[j + n / 2] = std::cos(d * omega);
  }
  return pe;
}

Vec column(const torch::Tensor& t) {  // 1-D tensor -> Vec
  auto d = t.to(torch::kDouble).contiguous();
  return Vec(d.data_ptr<double>(), d.data_ptr<double>() + d.numel());
}

TEST(LgruGlobalGuidance, MatchesNaiveCrossAttention) {
  torch::manual_seed(4);
  const auto config = tiny_config();
  GlobalGuidance guidance(config);
  std::map<std::string, torch::Tensor> p;
  {
    torch::NoGradGuard no_grad;
    for (auto& item : guidance->named_parameters()) {
      item.value().uniform_(-0.6, 0.6);  // LayerNorm gains too, so that nothing is the identity
      p[item.key()] = item.value().detach();
    }
  }
  auto affine = [&](const std::string& name) { return Affine{p.at(name + ".weight"), p.at(name + ".bias")}; };
  const int64_t b = 2, h = 2, w = 3, pixels = b * h * w;
  const int64_t cq = config.query_dim, heads = config.attention_heads, dh = cq / heads, l = config.latent_tokens;
  auto lookup = torch::randn({b, config.lookup_channels(), h, w});
  auto disparity = 20 * torch::rand({b, 1, h, w});
  auto gcv = torch::randn({pixels, l, config.latent_dim});

  torch::Tensor out;
  {
    torch::NoGradGuard no_grad;
    out = guidance(lookup, disparity, guidance->keys_values(gcv));
  }
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{b, cq, h, w}));

  for (int64_t bi = 0; bi < b; ++bi) {
    for (int64_t y = 0; y < h; ++y) {
      for (int64_t x = 0; x < w; ++x) {
        const int64_t pixel = (bi * h + y) * w + x;  // the GCV's pixel order
        Vec q = affine("query_encoder.2")(gelu(affine("query_encoder.0")(column(lookup[bi].select(1, y)
                                                                                      .select(1, x)))));
        const double d = disparity[bi][0][y][x].item<double>();
        Vec u = affine("q")(add(layer_norm(q, affine("norm1")), sine_reference(d, static_cast<size_t>(cq))));
        std::vector<Vec> keys, values;
        for (int64_t t = 0; t < l; ++t) {
          keys.push_back(affine("k")(column(gcv[pixel][t])));
          values.push_back(affine("v")(column(gcv[pixel][t])));
        }
        Vec attended(static_cast<size_t>(cq), 0.0);
        for (int64_t head = 0; head < heads; ++head) {
          Vec logits(static_cast<size_t>(l));
          double peak = -1e300;
          for (int64_t t = 0; t < l; ++t) {
            double s = 0;
            for (int64_t i = head * dh; i < (head + 1) * dh; ++i) s += u[i] * keys[t][i];
            logits[t] = s / std::sqrt(static_cast<double>(dh));
            peak = std::max(peak, logits[t]);
          }
          double total = 0;
          for (auto& v : logits) total += (v = std::exp(v - peak));
          for (int64_t t = 0; t < l; ++t) {
            for (int64_t i = head * dh; i < (head + 1) * dh; ++i) attended[i] += logits[t] / total * values[t][i];
          }
        }
        Vec concat = attended;
        concat.insert(concat.end(), q.begin(), q.end());  // [a, q]
        Vec e = add(q, affine("proj")(concat));
        e = add(e, affine("ffn.2")(gelu(affine("ffn.0")(layer_norm(e, affine("norm2"))))));
        for (int64_t c = 0; c < cq; ++c) {
          EXPECT_NEAR(out[bi][c][y][x].item<double>(), e[static_cast<size_t>(c)], 1e-4)
              << "pixel " << bi << "," << y << "," << x << " channel " << c;
        }
      }
    }
  }
}

TEST(LgruGlobalGuidance, KeysValuesShapesAndPixelCheck) {
  const auto config = tiny_config();
  GlobalGuidance guidance(config);
  auto memory = guidance->keys_values(torch::randn({12, config.latent_tokens, config.latent_dim}));
  EXPECT_EQ(memory.keys.sizes(), (std::vector<int64_t>{12, config.latent_tokens, config.query_dim}));
  EXPECT_EQ(memory.values.sizes(), (std::vector<int64_t>{12, config.latent_tokens, config.query_dim}));
  // 2 x 2 x 2 = 8 pixels do not match a GCV of 12.
  EXPECT_THROW(guidance(torch::randn({2, config.lookup_channels(), 2, 2}), torch::zeros({2, 1, 2, 2}), memory),
               c10::Error);
}

}  // namespace
}  // namespace mlg_stereo
