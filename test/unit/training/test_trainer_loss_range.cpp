// The trainer's loss covers the network's range: derived by Trainer itself, whatever the options say, and
// options that record another loss range (written when the loss had its own) are refused.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <string>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/trainer.hpp"
#include "../test_support.hpp"

namespace mlg_stereo {
namespace {

TEST(TrainerLossRange, IsTheNetworkRange) {
  SceneGeneratorOptions scene;
  scene.height = 64;
  scene.width = 128;
  scene.max_disparity = 16;
  TrainerOptions o;
  o.total_steps = 1;
  o.batch_size = 1;
  o.train_iterations = 2;
  o.max_disparity = 96;
  o.loss.max_disparity = 192;  // what a caller might leave: the Trainer does not use it
  o.augmentation.crop_height = 64;
  o.augmentation.crop_width = 128;
  Trainer trainer(create_model(load_builtin_config("tiny"), 0), o, std::make_shared<GeneratedSamples>(scene, 0));
  EXPECT_DOUBLE_EQ(trainer.options().loss.max_disparity, 96.0);
  // What checkpoints and model files record, and what reads back.
  const auto back = trainer_options_from_json(trainer_options_to_json(trainer.options()), "test");
  EXPECT_DOUBLE_EQ(back.loss.max_disparity, 96.0);
  EXPECT_EQ(back.max_disparity, 96);
}

TEST(TrainerLossRange, OptionsWithAnotherLossRangeAreRefused) {
  TrainerOptions o;
  o.max_disparity = 256;
  o.loss.max_disparity = 192;  // a run of version 0.7: fixed loss range, wider network range
  test::expect_error([&] { trainer_options_from_json(trainer_options_to_json(o), "run/checkpoint.safetensors"); },
                            "run/checkpoint.safetensors: loss_max_disparity 192 differs from the network range "
                            "max_disparity 256",
                            {});
}

}  // namespace
}  // namespace mlg_stereo
