// The self-supervised loss against known geometry: a textured plane at a constant disparity (the right view
// is the left one moved by d columns), where the truth is the minimum, the gradient points to it, a consistent
// pair of disparities has no left-right cost and an edge-aligned disparity step costs less smoothness than the
// same step on flat texture. Plus the row sampler against brute-force interpolation, and a trainer step mixing
// a generated pair with an unlabelled one.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/self_supervised_loss.hpp"
#include "mlg_stereo/training/trainer.hpp"

namespace mlg_stereo {
namespace {

namespace F = torch::nn::functional;

// left(x) = right(x - d) on a band-limited random texture, [1, 3, H, W] in 0..255.
std::pair<torch::Tensor, torch::Tensor> shifted_plane(int64_t h, int64_t w, int64_t d, uint64_t seed = 3) {
  torch::manual_seed(seed);
  auto texture = torch::rand({1, 3, h, w + d}) * 255;
  texture = F::avg_pool2d(texture, F::AvgPool2dFuncOptions(3).stride(1).padding(1).count_include_pad(false));
  return {texture.narrow(3, 0, w).contiguous(), texture.narrow(3, d, w).contiguous()};
}

SelfSupervisedLoss loss_at(const torch::Tensor& l, const torch::Tensor& r, const torch::Tensor& dl,
                           const torch::Tensor& dr, SelfSupervisedLossOptions o = {}) {
  return self_supervised_loss(l, r, {dl}, {dr}, o, SequenceLossOptions{});
}

TEST(SelfSupervisedLoss, RowSamplerMatchesLinearInterpolation) {
  const auto source = torch::rand({2, 3, 5, 11});
  const auto shift = torch::rand({2, 1, 5, 11}) * 6 - 1;  // -1..5 px, some leaving the image
  torch::Tensor inside;
  const auto got = sample_along_rows(source, shift, &inside);
  auto s = source.accessor<float, 4>();
  auto sh = shift.accessor<float, 4>();
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t y = 0; y < 5; ++y)
      for (int64_t x = 0; x < 11; ++x) {
        const double at = x - sh[b][0][y][x];
        const double clamped = std::clamp(at, 0.0, 10.0);
        const auto x0 = static_cast<int64_t>(std::floor(clamped)), x1 = std::min<int64_t>(x0 + 1, 10);
        const double f = clamped - x0;
        for (int64_t c = 0; c < 3; ++c) {
          const double want = (1 - f) * s[b][c][y][x0] + f * s[b][c][y][x1];
          ASSERT_NEAR(got[b][c][y][x].item<double>(), want, 1e-4) << b << " " << c << " " << y << " " << x;
        }
        ASSERT_EQ(inside[b][0][y][x].item<float>(), (at >= 0 && at <= 10) ? 1.0f : 0.0f);
      }
}

TEST(SelfSupervisedLoss, TrueDisparityIsTheMinimumAndHasNoLeftRightCost) {
  const int64_t d = 9;
  const auto [l, r] = shifted_plane(48, 96, d);
  const auto truth = torch::full({1, 1, 48, 96}, double(d));
  const auto at_truth = loss_at(l, r, truth, truth);
  EXPECT_LT(at_truth.photometric.item<double>(), 5e-3);  // SSIM windows at the image border only
  EXPECT_LT(at_truth.left_right.item<double>(), 1e-6);
  for (double off : {-3.0, -1.5, 1.5, 3.0}) {
    const auto wrong = truth + off;
    EXPECT_GT(loss_at(l, r, wrong, wrong).photometric.item<double>(), 20 * at_truth.photometric.item<double>() + 0.01)
        << "offset " << off;
  }
}

TEST(SelfSupervisedLoss, GradientPointsTowardsTheTrueDisparity) {
  const int64_t d = 7;
  const auto [l, r] = shifted_plane(40, 80, d, 5);
  for (double off : {-1.3, 1.3}) {
    auto offset = torch::full({}, off, torch::requires_grad());
    const auto disparity = torch::full({1, 1, 40, 80}, double(d)) + offset;
    loss_at(l, r, disparity, disparity).total.backward();
    EXPECT_GT(offset.grad().item<double>() * off, 0) << "offset " << off;  // descent moves towards d
  }
}

TEST(SelfSupervisedLoss, LeftRightTermMeasuresTheDisagreementInPixels) {
  const auto [l, r] = shifted_plane(32, 64, 5);
  const auto dl = torch::full({1, 1, 32, 64}, 5.0);
  SelfSupervisedLossOptions o;
  o.occlusion_tolerance = 100;
  EXPECT_NEAR(loss_at(l, r, dl, dl + 2.0, o).left_right.item<double>(), 2.0, 1e-4);
}

TEST(SelfSupervisedLoss, DisparityStepAtAnImageEdgeCostsLessSmoothness) {
  const int64_t h = 32, w = 64;
  auto dl = torch::full({1, 1, h, w}, 4.0);
  dl.narrow(3, w / 2, w / 2).fill_(12.0);  // a step between columns w/2 - 1 and w/2
  auto smoothness_cost = [&](const torch::Tensor& image) {
    SelfSupervisedLossOptions o;
    o.ssim_share = 0, o.left_right = 0, o.smoothness = 1, o.weight = 1;
    // The same image as both views; the smoothness term is what the two calls differ by.
    const auto with = loss_at(image, image, dl, dl, o).total.item<double>();
    o.smoothness = 0;
    return with - loss_at(image, image, dl, dl, o).total.item<double>();
  };
  const auto flat = torch::full({1, 3, h, w}, 128.0);
  auto edge = torch::zeros({1, 3, h, w});
  edge.narrow(3, w / 2, w / 2).fill_(255.0);  // an edge exactly where the disparity steps
  const double on_flat = smoothness_cost(flat), on_edge = smoothness_cost(edge);
  // d / mean(d) steps by 8 / 8 at one column of w - 1 differences; an edge of 1.0 damps it by exp(-1).
  EXPECT_NEAR(on_flat, 1.0 / (w - 1), 1e-5);
  EXPECT_NEAR(on_edge / on_flat, std::exp(-1.0), 1e-4);
}

TEST(SelfSupervisedLoss, RejectsMismatchedInputs) {
  const auto [l, r] = shifted_plane(16, 32, 2);
  const auto d = torch::zeros({1, 1, 16, 32});
  EXPECT_THROW(self_supervised_loss(l, r, {d}, {}, {}, {}), std::invalid_argument);
  EXPECT_THROW(self_supervised_loss(l, r, {d}, {torch::zeros({1, 1, 16, 31})}, {}, {}), std::invalid_argument);
  EXPECT_THROW(self_supervised_loss(l, r.narrow(3, 0, 30), {d}, {d}, {}, {}), std::invalid_argument);
}

// Index 0: a generated pair with ground truth; index 1: the same kind of pair, its ground truth withheld.
class HalfUnlabelled : public SampleSource {
 public:
  StereoSample sample(uint64_t index) const override {
    SceneGeneratorOptions o;
    o.height = 64, o.width = 128, o.max_disparity = 16, o.max_layers = 3;
    auto s = SceneGenerator(o, 21).sample(index);
    if (index % 2 == 1) {
      s.labelled = false;
      s.disparity = torch::zeros_like(s.disparity);
      s.valid = torch::zeros_like(s.valid);
    }
    return s;
  }
  std::string describe() const override { return "half unlabelled"; }
};

TEST(SelfSupervisedLoss, TrainerStepMixesBothLossesAndSkipsNothing) {
  TrainerOptions o;
  o.total_steps = 2, o.batch_size = 2, o.train_iterations = 2, o.max_disparity = 64;
  o.augmentation.crop_height = 64, o.augmentation.crop_width = 128;
  o.augmentation.spatial = false;
  auto source = std::make_shared<HalfUnlabelled>();
  Trainer trainer(create_model(load_builtin_config("tiny"), 1), o, source);
  const auto b = trainer.batch(0);
  ASSERT_EQ(b.unlabelled, std::vector<int64_t>{1});
  EXPECT_EQ(b.valid[1].sum().item<double>(), 0.0);  // never supervised, whatever the sample carried
  const auto s = trainer.step();
  EXPECT_FALSE(s.skipped) << s.skip_reason;
  EXPECT_GT(s.valid_pixels, 0);
  EXPECT_GT(s.loss_self_supervised, 0);
  EXPECT_GT(s.photometric, 0);
  EXPECT_NEAR(s.loss, s.loss_initial + s.loss_iterative + s.loss_self_supervised, 1e-3 * s.loss);

  o.self_supervised.weight = 0;
  Trainer unweighted(create_model(load_builtin_config("tiny"), 1), o, source);
  EXPECT_EQ(unweighted.step().loss_self_supervised, 0.0);
}

}  // namespace
}  // namespace mlg_stereo
