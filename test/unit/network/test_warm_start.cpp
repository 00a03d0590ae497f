// The network's warm start (RunSettings::initial_disparity) and convergence stop, against loops written from
// their definitions.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/mlg_stereo_model.hpp"

using namespace mlg_stereo;

namespace {

// The definition, one cell at a time: the 4x4 cell's known values (finite, >= 0) of the padded map
// (replicated borders) averaged and divided by 4, clamped to [0, bins - 1], where at least 8 of 16 are known
// and the result is within kWarmStartTolerance / 4 of d0; d0 elsewhere.
torch::Tensor warm_start_by_loops(const torch::Tensor& initial, const Padding& p, const torch::Tensor& d0, int64_t bins) {
  const auto h = initial.size(2), w = initial.size(3);
  auto at = [&](int64_t y, int64_t x) {  // replicate padding
    const auto yy = std::clamp<int64_t>(y - p.top, 0, h - 1), xx = std::clamp<int64_t>(x - p.left, 0, w - 1);
    return initial[0][0][yy][xx].item<double>();
  };
  auto out = d0.clone();
  for (int64_t cy = 0; cy < d0.size(2); ++cy) {
    for (int64_t cx = 0; cx < d0.size(3); ++cx) {
      double sum = 0;
      int known = 0;
      for (int64_t y = 4 * cy; y < 4 * cy + 4; ++y) {
        for (int64_t x = 4 * cx; x < 4 * cx + 4; ++x) {
          const double v = at(y, x);
          if (std::isfinite(v) && v >= 0) sum += v, ++known;
        }
      }
      if (known < 8) continue;
      const double q = std::clamp(sum / known / 4.0, 0.0, static_cast<double>(bins - 1));
      const double own = d0[0][0][cy][cx].item<double>();
      if (std::abs(q - own) <= kWarmStartTolerance / 4.0) out[0][0][cy][cx] = q;
    }
  }
  return out;
}

}  // namespace

TEST(WarmStart, StartIsThePreviousResultWhereKnownAndAgreeingElseD0) {
  torch::manual_seed(3);
  const int64_t h = 50, w = 70, bins = 24;  // padded to 64 x 96 (7/7 rows, 13/13 columns)
  const auto padding = Padding::to_multiple(h, w, 32);
  const auto d0 = torch::rand({1, 1, 16, 24}) * (bins - 1);
  // Half the cells close to d0 (within the tolerance), half far from it; holes and negative values unknown.
  const auto near = torch::nn::functional::interpolate(
      d0 + (torch::rand({1, 1, 16, 24}) - 0.5) * 1.5,
      torch::nn::functional::InterpolateFuncOptions().size(std::vector<int64_t>{64, 96}).mode(torch::kNearest));
  auto initial = padding.unpad(near * 4.0 + (torch::rand({1, 1, 64, 96}) - 0.5) * 2.0).contiguous();
  initial.masked_fill_(torch::rand(initial.sizes()) < 0.3, NAN);
  initial.masked_fill_(torch::rand(initial.sizes()) < 0.05, -1.0);
  initial.narrow(3, 0, 20).add_(40.0);  // far from d0 on the left: d0 stays there
  const auto expected = warm_start_by_loops(initial, padding, d0, bins);
  const auto got = warm_start_disparity(initial, padding, d0, bins);
  EXPECT_TRUE(torch::allclose(got, expected, 1e-5, 1e-5)) << (got - expected).abs().max().item<double>();
  // Both branches occur: some cells take the previous result, some keep d0.
  const auto taken = (got - d0).abs() > 1e-6;
  EXPECT_GT(taken.sum().item<int64_t>(), 20);
  EXPECT_GT((~taken).sum().item<int64_t>(), 20);
  EXPECT_TRUE(torch::equal(warm_start_disparity(torch::Tensor(), padding, d0, bins), d0));
}

TEST(WarmStart, UnknownStartEqualsColdAndConvergenceStopsEarly) {
  auto model = create_model(load_builtin_config("tiny"), 7);
  model->eval();
  torch::NoGradGuard no_grad;
  torch::manual_seed(5);
  const auto l = torch::rand({1, 3, 96, 128}) * 255, r = torch::rand({1, 3, 96, 128}) * 255;
  RunSettings cold(4, 64);
  const auto a = model->forward(l, r, cold);
  RunSettings unknown = cold;
  unknown.initial_disparity = torch::full({1, 1, 96, 128}, NAN);
  EXPECT_TRUE(torch::equal(model->forward(l, r, unknown).disparity, a.disparity));
  // Starting from the cold result itself changes the outcome (the start is used) and stays finite.
  RunSettings warm = cold;
  warm.initial_disparity = a.disparity;
  const auto b = model->forward(l, r, warm);
  EXPECT_TRUE(torch::isfinite(b.disparity).all().item<bool>());
  EXPECT_FALSE(torch::equal(b.disparity, a.disparity));
  // Convergence: a threshold no update reaches runs every iteration, one every update is below stops at 1.
  RunSettings strict = cold;
  strict.convergence_px = 1e-12;
  const auto all = model->forward(l, r, strict);
  EXPECT_EQ(all.iterations_used, 4);
  EXPECT_GE(all.last_update_px, 0.0);
  RunSettings loose = cold;
  loose.convergence_px = 1e12;
  const auto one = model->forward(l, r, loose);
  EXPECT_EQ(one.iterations_used, 1);
  EXPECT_EQ(a.last_update_px, -1.0);  // not measured without a threshold
  EXPECT_THROW(model->forward(l, r, [&] { RunSettings s = cold; s.initial_disparity = torch::zeros({1, 1, 90, 128}); return s; }()),
               c10::Error);
}
