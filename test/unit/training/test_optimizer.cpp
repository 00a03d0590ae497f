// AdamW against libtorch's own torch::optim::AdamW, and the one-cycle schedule against PyTorch's OneCycleLR
// (Debian's python3-torch, run at test time) and its defining points.
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/training/adamw.hpp"
#include "mlg_stereo/training/one_cycle_schedule.hpp"

namespace mlg_stereo {
namespace {

torch::Tensor quadratic_loss(const torch::Tensor& w) { return ((w - 3.0).pow(2) * torch::arange(1, 5).view({2, 2})).sum(); }

TEST(AdamW, MatchesLibtorchAdamWOverSeveralSteps) {
  torch::manual_seed(3);
  const auto init = torch::randn({2, 2});
  auto ours = init.clone().requires_grad_(), theirs = init.clone().requires_grad_();
  AdamWOptions o;
  o.weight_decay = 0.1;
  AdamW mine({{"w", ours}}, o);
  torch::optim::AdamW reference({theirs}, torch::optim::AdamWOptions(0.05).weight_decay(0.1).eps(1e-8));
  for (int step = 0; step < 6; ++step) {
    mine.zero_grad();
    quadratic_loss(ours).backward();
    mine.step(0.05);
    reference.zero_grad();
    quadratic_loss(theirs).backward();
    reference.step();
  }
  EXPECT_TRUE(torch::allclose(ours, theirs, 1e-6, 1e-6)) << ours << theirs;
  EXPECT_EQ(mine.steps_taken(), 6);
}

TEST(AdamW, StateRoundTripsAndRejectsMismatches) {
  auto w = torch::ones({3}).requires_grad_();
  AdamW a({{"w", w}}, {});
  quadratic_loss(torch::cat({w, torch::zeros({1})}).view({2, 2})).backward();
  a.step(0.1);
  const auto state = a.state();
  ASSERT_EQ(state.size(), 2u);
  auto w2 = w.detach().clone().requires_grad_();
  AdamW b({{"w", w2}}, {});
  b.load_state(state, a.steps_taken());
  EXPECT_TRUE(torch::equal(b.state().at("exp_avg.w"), state.at("exp_avg.w")));
  EXPECT_EQ(b.steps_taken(), 1);
  TensorMap wrong{{"exp_avg.w", torch::zeros({4})}, {"exp_avg_sq.w", torch::zeros({3})}};
  EXPECT_THROW(b.load_state(wrong, 1), std::runtime_error);
  EXPECT_THROW(b.load_state({}, 1), std::runtime_error);
}

TEST(OneCycleSchedule, DefiningPoints) {
  OneCycleSchedule s;
  s.max_lr = 2e-4;
  s.total_steps = 1100;  // warm-up ends at step 10
  EXPECT_DOUBLE_EQ(s.learning_rate(0), 2e-4 / 25);
  EXPECT_DOUBLE_EQ(s.learning_rate(10), 2e-4);
  EXPECT_NEAR(s.learning_rate(5), 2e-4 / 25 + 0.5 * (2e-4 - 2e-4 / 25), 1e-15);
  EXPECT_NEAR(s.learning_rate(1099), 2e-4 / 25 / 1e4, 1e-15);
  EXPECT_NEAR(s.learning_rate(5000), 2e-4 / 25 / 1e4, 1e-15);
  EXPECT_GT(s.learning_rate(500), s.learning_rate(600));
}

// PyTorch's OneCycleLR, as IGEV's fetch_optimizer builds it, printed for every step.
std::vector<double> pytorch_one_cycle(double max_lr, int total) {
  std::ostringstream cmd;
  cmd << "/usr/bin/python3 -c \"import torch\n"
      << "p = [torch.nn.Parameter(torch.zeros(1))]\n"
      << "o = torch.optim.AdamW(p, lr=" << max_lr << ")\n"
      << "s = torch.optim.lr_scheduler.OneCycleLR(o, " << max_lr << ", " << total
      << ", pct_start=0.01, cycle_momentum=False, anneal_strategy='linear')\n"
      << "for i in range(" << total << "):\n"
      << "    print(repr(s.get_last_lr()[0])); o.step(); s.step()\n\" 2>/dev/null";
  std::vector<double> lrs;
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.str().c_str(), "r"), pclose);
  if (!pipe) return lrs;
  char line[128];
  while (fgets(line, sizeof line, pipe.get())) lrs.push_back(std::stod(line));
  return lrs;
}

TEST(OneCycleSchedule, MatchesPyTorchOneCycleLR) {
  const int total = 700;  // warm-up ends at 6: a fractional phase boundary
  const auto expected = pytorch_one_cycle(3e-4, total);
  if (expected.size() != static_cast<size_t>(total)) {
    GTEST_SKIP() << "Debian's python3-torch (/usr/bin/python3 with torch) is not installed: no PyTorch reference";
  }
  OneCycleSchedule s;
  s.max_lr = 3e-4;
  s.total_steps = total;
  for (int i = 0; i < total; ++i) ASSERT_NEAR(s.learning_rate(i), expected[i], 1e-12) << "step " << i;
}

}  // namespace
}  // namespace mlg_stereo
