// The selective ConvGRU against the paper's equations (architecture.md 5.2 step 6), with convolutions
// written as explicit loops over tiny tensors; both forms (split for inference, concatenated for training).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include <torch/torch.h>

#include "mlg_stereo/network/selective_conv_gru.hpp"

namespace mlg_stereo {
namespace {

using Acc = torch::TensorAccessor<double, 3>;

// Zero-padded "same" convolution of x: Cin x H x W (double) -> Cout x H x W.
torch::Tensor naive_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const int64_t cout = weight.size(0), cin = weight.size(1), k = weight.size(2), pad = k / 2;
  const int64_t h = x.size(1), w = x.size(2);
  auto wd = weight.to(torch::kDouble);
  auto out = torch::zeros({cout, h, w}, torch::kDouble);
  auto xa = x.accessor<double, 3>();
  auto wa = wd.accessor<double, 4>();
  auto oa = out.accessor<double, 3>();
  for (int64_t o = 0; o < cout; ++o) {
    for (int64_t y = 0; y < h; ++y) {
      for (int64_t c = 0; c < w; ++c) {
        double s = bias[o].item<double>();
        for (int64_t i = 0; i < cin; ++i) {
          for (int64_t dy = 0; dy < k; ++dy) {
            for (int64_t dx = 0; dx < k; ++dx) {
              const int64_t yy = y + dy - pad, xx = c + dx - pad;
              if (yy >= 0 && yy < h && xx >= 0 && xx < w) s += wa[o][i][dy][dx] * xa[i][yy][xx];
            }
          }
        }
        oa[o][y][c] = s;
      }
    }
  }
  return out;
}

// One branch by the equations, on the first batch item (all tensors Ch x H x W, double).
torch::Tensor branch_reference(const std::map<std::string, torch::Tensor>& p, const std::string& prefix,
                               const torch::Tensor& h, const torch::Tensor& x, const torch::Tensor& cz,
                               const torch::Tensor& cr, const torch::Tensor& ch) {
  auto conv = [&](const std::string& name, const torch::Tensor& in) {
    return naive_conv(in, p.at(prefix + name + ".weight"), p.at(prefix + name + ".bias"));
  };
  auto hx = torch::cat({h, x}, 0);
  auto z = torch::sigmoid(conv("convz", hx) + cz);
  auto r = torch::sigmoid(conv("convr", hx) + cr);
  auto q = torch::tanh(conv("convq", torch::cat({r * h, x}, 0)) + ch);
  return (1 - z) * h + z * q;
}

void check_against_formula(bool with_bias) {
  torch::manual_seed(with_bias ? 5 : 6);
  const int64_t hidden = 2, input = 3, height = 3, width = 4;
  SelectiveConvGru gru(hidden, input);
  std::map<std::string, torch::Tensor> p;
  for (auto& item : gru->named_parameters()) p[item.key()] = item.value().detach();
  auto h = torch::randn({1, hidden, height, width}).tanh();
  auto x = torch::randn({1, input, height, width});
  auto attention = torch::rand({1, 1, height, width});
  GruContextBias bias;
  auto zero = torch::zeros({hidden, height, width}, torch::kDouble);
  torch::Tensor cz = zero, cr = zero, ch = zero;
  if (with_bias) {
    bias = {torch::randn({1, hidden, height, width}), torch::randn({1, hidden, height, width}),
            torch::randn({1, hidden, height, width})};
    cz = bias.z[0].to(torch::kDouble);
    cr = bias.r[0].to(torch::kDouble);
    ch = bias.h[0].to(torch::kDouble);
  }
  torch::Tensor inference;  // without grad mode: the split convolutions (ConvGruImpl::forward_split)
  {
    torch::NoGradGuard no_grad;
    inference = gru(h, x, attention, bias);
  }
  const auto training = gru(h, x, attention, bias);  // with gradients: [h; x] concatenated
  EXPECT_TRUE(training.requires_grad());
  auto hd = h[0].to(torch::kDouble), xd = x[0].to(torch::kDouble), a = attention[0].to(torch::kDouble);
  auto small = branch_reference(p, "small_gru.", hd, xd, cz, cr, ch);
  auto large = branch_reference(p, "large_gru.", hd, xd, cz, cr, ch);
  auto expected = a * small + (1 - a) * large;
  EXPECT_LT((inference[0].to(torch::kDouble) - expected).abs().max().item<double>(), 1e-5);
  EXPECT_LT((training[0].detach().to(torch::kDouble) - expected).abs().max().item<double>(), 1e-5);
  EXPECT_EQ(p.at("small_gru.convz.weight").size(2), 1);
  EXPECT_EQ(p.at("large_gru.convq.weight").size(2), 3);
}

TEST(LgruSelectiveConvGru, MatchesFormulaWithContextBiases) { check_against_formula(true); }

TEST(LgruSelectiveConvGru, MatchesFormulaWithoutBiases) { check_against_formula(false); }

TEST(LgruSelectiveConvGru, AttentionSelectsBranch) {
  torch::manual_seed(7);
  SelectiveConvGru gru(4, 5);
  auto h = torch::randn({2, 4, 3, 5}), x = torch::randn({2, 5, 3, 5});
  torch::NoGradGuard no_grad;
  auto only_small = gru(h, x, torch::ones({2, 1, 3, 5}), GruContextBias{});
  auto branch = std::dynamic_pointer_cast<ConvGruImpl>(gru->named_children()["small_gru"]);
  ASSERT_TRUE(branch);
  EXPECT_TRUE(torch::allclose(only_small, branch->forward(h, x, {})));
}

}  // namespace
}  // namespace mlg_stereo
