// The trainer on the tiny configuration: one step lowers the loss, a few dozen steps overfit one generated
// pair, a checkpointed and resumed run equals an uninterrupted one, and augmentation keeps the views and the
// ground truth consistent.
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/trainable_parameters.hpp"
#include "mlg_stereo/training/trainer.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "../test_support.hpp"
#include "training_test_support.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;

SceneGeneratorOptions small_scene() {
  SceneGeneratorOptions o;
  o.height = 64;
  o.width = 128;
  o.max_disparity = 16;
  o.max_layers = 4;
  return o;
}


TrainerOptions plain_options(int64_t steps) {
  TrainerOptions o;
  o.total_steps = steps;
  o.batch_size = 1;
  o.train_iterations = 3;
  o.max_disparity = 64;
  o.augmentation.crop_height = 64;
  o.augmentation.crop_width = 128;
  o.augmentation.spatial = o.augmentation.colour = false;
  o.augmentation.eraser_probability = o.augmentation.vertical_jitter_probability = 0;
  return o;
}

MlgStereo tiny(uint64_t seed) { return create_model(load_builtin_config("tiny"), seed); }

// EPE of the model in inference mode on a batch.
double epe_on(MlgStereo& model, const TrainingBatch& b, int64_t iterations) {
  torch::NoGradGuard no_grad;
  model->eval();
  const auto out = model->forward(b.left, b.right, RunSettings{iterations, 64, false});
  const auto mask = b.valid >= 0.5;
  return (out.disparity - b.disparity).abs().masked_select(mask).mean().item<double>();
}

double loss_on(MlgStereo& model, const TrainingBatch& b, const TrainerOptions& o) {
  torch::NoGradGuard no_grad;
  model->train();
  freeze_batchnorm(*model);
  const auto out = model->forward(b.left, b.right, RunSettings{o.train_iterations, o.max_disparity, true});
  return sequence_loss(out.initial, out.iterations, b.disparity, b.valid, o.loss).total.item<double>();
}

TEST(Trainer, OneStepChangesTheWeightsAndLowersTheLoss) {
  auto source = std::make_shared<test::OnePair>(SceneGenerator(small_scene(), 5).sample(0));
  auto o = plain_options(1);
  o.learning_rate = 2.5e-2;  // step 0 of the one-cycle schedule runs at lr / 25 = 1e-3
  auto model = tiny(1);
  Trainer trainer(model, o, source);
  const auto b = trainer.batch(0);
  const double before = loss_on(model, b, o);
  const auto weights_before = model->cost_volume->parameters().front().clone();
  const auto stats = trainer.step();
  EXPECT_FALSE(stats.skipped);
  EXPECT_NEAR(stats.loss, before, 1e-3 * before);
  EXPECT_FALSE(torch::equal(weights_before, model->cost_volume->parameters().front()));
  EXPECT_LT(loss_on(model, b, o), before);
}

TEST(Trainer, OverfitsOneGeneratedPair) {
  auto source = std::make_shared<test::OnePair>(SceneGenerator(small_scene(), 11).sample(0));
  auto o = plain_options(40);
  o.learning_rate = 2e-3;
  auto model = tiny(2);
  Trainer trainer(model, o, source);
  const auto b = trainer.batch(0);
  const double before = epe_on(model, b, o.train_iterations);
  while (!trainer.finished()) trainer.step();
  const double after = epe_on(model, b, o.train_iterations);
  std::cout << "[ overfit  ] EPE " << before << " px -> " << after << " px after 40 steps\n";
  EXPECT_LT(after, 0.5 * before);
}

TEST(Trainer, CheckpointResumeEqualsAnUninterruptedRun) {
  const test::ScratchDir scratch;
  const auto& dir = scratch.path();
  auto scene = small_scene();
  scene.height = 80;
  scene.width = 160;
  auto source = std::make_shared<GeneratedSamples>(scene, 3);
  auto o = plain_options(4);
  o.augmentation = AugmentationOptions{};  // everything on: its randomness must resume too
  o.augmentation.crop_height = 64;
  o.augmentation.crop_width = 128;
  o.learning_rate = 1e-2;

  auto straight = tiny(4);
  Trainer a(straight, o, source);
  for (int i = 0; i < 4; ++i) a.step();

  auto first = tiny(4);
  Trainer b(first, o, source);
  b.step();
  b.step();
  const auto path = (dir / "checkpoint.safetensors").string();
  b.save_checkpoint(path);
  EXPECT_EQ(read_checkpoint_info(path).step, 2);

  auto resumed = tiny(99);  // different initial weights: everything must come from the checkpoint
  Trainer c(resumed, o, source);
  c.load_checkpoint(path);
  EXPECT_EQ(c.next_step(), 2);
  c.step();
  c.step();
  const auto pa = straight->named_parameters();
  const auto pc = resumed->named_parameters();
  for (const auto& item : pa) {
    ASSERT_TRUE(torch::equal(item.value(), pc[item.key()])) << item.key();
  }
}

TEST(Trainer, CheckpointOfAnotherConfigurationIsRejected) {
  const test::ScratchDir scratch;
  const auto& dir = scratch.path();
  auto source = std::make_shared<test::OnePair>(SceneGenerator(small_scene(), 5).sample(0));
  auto model = tiny(1);
  Trainer t(model, plain_options(2), source);
  const auto path = (dir / "ck.safetensors").string();
  t.save_checkpoint(path);
  auto config = load_builtin_config("tiny");
  config.hidden_dim = 48;
  Trainer other(create_model(config, 1), plain_options(2), source);
  EXPECT_THROW(other.load_checkpoint(path), std::runtime_error);
  save_model((dir / "model.safetensors").string(), model);
  EXPECT_THROW(read_checkpoint_info((dir / "model.safetensors").string()), std::runtime_error);
}

TEST(Trainer, CheckpointWrittenBeforeAConfigFieldExistedResumes) {
  const test::ScratchDir scratch;
  const auto& dir = scratch.path();
  auto source = std::make_shared<test::OnePair>(SceneGenerator(small_scene(), 5).sample(0));
  Trainer t(tiny(1), plain_options(2), source);
  const auto path = (dir / "ck.safetensors").string();
  t.save_checkpoint(path);
  // Rewrite the file as an older version did: its configuration without "patch_stride" (default 8).
  auto file = load_safetensors(path);
  auto& config = file.metadata.at("config");
  const auto at = config.find("\"patch_stride\"");
  ASSERT_NE(at, std::string::npos);
  config.erase(at, config.find('\n', at) + 1 - at);
  ASSERT_EQ(config.find("patch_stride"), std::string::npos);
  save_safetensors(path, file.tensors, file.metadata);
  Trainer resumed(tiny(2), plain_options(2), source);
  EXPECT_NO_THROW(resumed.load_checkpoint(path));
}

TEST(Trainer, OptionsRoundTripThroughJsonAndRejectUnknownKeys) {
  TrainerOptions o;
  o.total_steps = 1234;
  o.seed = 0xFFFFFFFFFFFFFFF1ull;
  o.loss.literal_gamma = true;
  o.augmentation.hue = 0.01;
  o.datasets = {"sceneflow:/a", "kitti2015:/b"};
  const auto back = trainer_options_from_json(trainer_options_to_json(o), "test");
  EXPECT_EQ(trainer_options_to_json(back), trainer_options_to_json(o));
  EXPECT_EQ(back.seed, o.seed);
  EXPECT_THROW(trainer_options_from_json("{\"total_step\": 3}", "test"), std::runtime_error);
  EXPECT_THROW(trainer_options_from_json("{\"batch_size\": \"two\"}", "test"), std::runtime_error);
}

TEST(Trainer, BackboneFreezingFollowsTheBlockCount) {
  auto config = load_builtin_config("tiny");
  auto model = create_model(config, 0);
  const auto all = set_trainable_parameters(model, -1).size();  // tiny trains all 4 of its blocks
  EXPECT_EQ(all, model->parameters().size());
  set_trainable_parameters(model, 1);
  for (const auto& item : model->named_parameters()) {
    const auto& k = item.key();
    const bool backbone = k.rfind("feature_network.backbone.", 0) == 0;
    const bool expect = !backbone || k.find("norm") != std::string::npos || k.find("blocks.3.") != std::string::npos;
    EXPECT_EQ(item.value().requires_grad(), expect) << k;
  }
}

TEST(Augmentation, ScaledAndCroppedViewsStayConsistentWithTheirDisparity) {
  auto scene = small_scene();
  scene.height = 96;
  scene.width = 192;
  scene.photometric = false;
  scene.min_texture_wavelength = 6.0;
  scene.min_edge_width = 3.0;
  const auto sample = SceneGenerator(scene, 21).sample(0);
  AugmentationOptions o;
  o.crop_height = 64;
  o.crop_width = 128;
  o.colour = false;
  o.eraser_probability = 0;
  o.vertical_jitter_probability = 0;
  for (uint64_t seed = 0; seed < 4; ++seed) {
    const auto a = augment_sample(sample, o, seed);
    ASSERT_EQ(a.left.sizes(), (std::vector<int64_t>{3, 64, 128}));
    ASSERT_EQ(a.disparity.sizes(), (std::vector<int64_t>{1, 64, 128}));
    // Warp the right view by the (scaled) disparity: valid pixels away from the borders match the left.
    const auto xs = torch::arange(128, torch::kFloat).view({1, 1, 128}) - a.disparity;
    const auto grid_x = xs / 127.0 * 2.0 - 1.0;
    const auto grid_y = (torch::arange(64, torch::kFloat).view({1, 64, 1}) / 63.0 * 2.0 - 1.0).expand_as(grid_x);
    const auto grid = torch::stack({grid_x[0], grid_y[0]}, -1).unsqueeze(0);
    const auto warped = torch::nn::functional::grid_sample(
        a.right.unsqueeze(0), grid, torch::nn::functional::GridSampleFuncOptions().align_corners(true))[0];
    const auto inside = (xs >= 2) & (xs <= 125);
    const auto mask = ((a.valid > 0.5) & inside).expand_as(a.left);
    ASSERT_GT(mask.sum().item<int64_t>(), 3 * 64 * 20);
    const double err = (warped - a.left).abs().masked_select(mask).median().item<double>();
    EXPECT_LT(err, 4.0) << "seed " << seed;
  }
}

TEST(Augmentation, IsDeterministicPerSeed) {
  const auto sample = SceneGenerator(small_scene(), 2).sample(0);
  AugmentationOptions o;
  o.crop_height = 48;
  o.crop_width = 96;
  const auto a = augment_sample(sample, o, 7), b = augment_sample(sample, o, 7), c = augment_sample(sample, o, 8);
  EXPECT_TRUE(torch::equal(a.left, b.left));
  EXPECT_TRUE(torch::equal(a.right, b.right));
  EXPECT_FALSE(torch::equal(a.left, c.left));
}

}  // namespace
}  // namespace mlg_stereo
