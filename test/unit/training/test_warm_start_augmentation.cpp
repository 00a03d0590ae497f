// What training shows the warm start (training/warm_start_augmentation.hpp), against its definition.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/training/warm_start_augmentation.hpp"

using namespace mlg_stereo;

TEST(WarmStartAugmentation, WithoutChangesItIsTheGroundTruthWithItsHoles) {
  torch::manual_seed(2);
  const auto gt = torch::rand({2, 1, 40, 56}) * 50;
  const auto valid = (torch::rand({2, 1, 40, 56}) > 0.2).to(torch::kFloat);
  WarmStartAugmentation none;
  none.max_shift = 0, none.max_blur = 1, none.noise_px = 0, none.hole_fraction = 0;
  auto generator = at::detail::createCPUGenerator(4);
  const auto out = previous_frame_like(gt, valid, none, generator);
  ASSERT_EQ(out.sizes(), gt.sizes());
  const auto known = valid > 0.5;
  EXPECT_TRUE(torch::equal(torch::isfinite(out), known));
  EXPECT_TRUE(torch::equal(out.masked_select(known), gt.masked_select(known)));
}

TEST(WarmStartAugmentation, ShiftsBlursAddsNoiseAndHolesLikeAPreviousFrame) {
  // A vertical edge at x = 28 between 10 and 40 px: shifted by up to 8 px, blurred, 0.5 px noise.
  auto gt = torch::full({1, 1, 32, 56}, 10.0);
  gt.narrow(3, 28, 28).fill_(40.0);
  const auto valid = torch::ones_like(gt);
  WarmStartAugmentation o;
  o.hole_fraction = 0.25;
  int moved = 0;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    auto generator = at::detail::createCPUGenerator(seed);
    const auto out = previous_frame_like(gt, valid, o, generator);
    const auto known = torch::isfinite(out);
    const double holes = 1.0 - known.to(torch::kFloat).mean().item<double>();
    EXPECT_GT(holes, 0.02) << seed;  // 8x8 cells and the band shifted in from outside
    EXPECT_LT(holes, 0.7) << seed;
    const auto values = out.masked_select(known);
    EXPECT_GT(values.min().item<double>(), 10.0 - 3.0) << seed;  // a blur never leaves the range, noise 0.5 px
    EXPECT_LT(values.max().item<double>(), 40.0 + 3.0) << seed;
    // Where is the edge in row 0 (the first column above 25 px)?
    const auto row = out[0][0][0];
    for (int64_t x = 0; x < 56; ++x) {
      const double v = row[x].item<double>();
      if (std::isfinite(v) && v > 25.0) {
        moved += x != 28 ? 1 : 0;
        break;
      }
    }
    // The same generator state gives the same start.
    auto again = at::detail::createCPUGenerator(seed);
    const auto repeat = previous_frame_like(gt, valid, o, again);
    EXPECT_TRUE(torch::equal(torch::nan_to_num(repeat, -1), torch::nan_to_num(out, -1))) << seed;
  }
  EXPECT_GE(moved, 4);  // most draws shift the edge
}
