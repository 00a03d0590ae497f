// The model files that ship in models/ against generated scenes they were not trained on (seeds the training
// runs never drew): a model that lost its matching, or a file replaced by an untrained one, fails here.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/evaluation/metrics.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/scene_generator.hpp"

namespace mlg_stereo {
namespace {

constexpr uint64_t kHeldOutSeed = 987654321;  // training runs use small seeds (0, 1, 11)
constexpr int kScenes = 3;

struct SceneScores {
  double epe = 0, bad_3 = 0;  // means over the scenes; pixels visible in both views
};

// Classic 320x160 scenes with disparities up to 40 px, 8 iterations at range 64: well inside what every shipped
// model was trained on.
SceneScores score_on_generated_scenes(const std::string& path) {
  auto loaded = load_model(path);
  loaded.model->eval();
  SceneGeneratorOptions options;
  options.height = 160;
  options.width = 320;
  options.max_disparity = 40;
  const SceneGenerator generator(options, kHeldOutSeed);
  SceneScores scores;
  torch::InferenceMode inference;
  for (int i = 0; i < kScenes; ++i) {
    const auto scene = generator.sample(static_cast<uint64_t>(i));
    const auto out = loaded.model->forward(scene.left.unsqueeze(0), scene.right.unsqueeze(0), RunSettings{8, 64, false});
    const auto m = compute_metrics(out.disparity[0], scene.disparity, scene.valid);
    scores.epe += m.epe / kScenes;
    scores.bad_3 += m.bad_3 / kScenes;
  }
  return scores;
}

std::string shipped(const std::string& name) { return std::string(MLG_SOURCE_DIR) + "/models/" + name; }

// The shipped file must exist (it is part of the repository) and match the held-out scenes.
void expect_matches_held_out_scenes(const std::string& label, const std::string& file) {
  const auto path = shipped(file);
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " is part of the repository";
  const auto s = score_on_generated_scenes(path);
  std::cout << "[ shipped  ] " << label << ": EPE " << s.epe << " px, bad-3 " << s.bad_3 << " %\n";
  EXPECT_LT(s.epe, 1.5) << path;
  EXPECT_LT(s.bad_3, 10.0) << path;
}

TEST(ShippedModels, DefaultModelMatchesHeldOutScenes) {
  expect_matches_held_out_scenes("default", "mlg_stereo_default.safetensors");
}

// The default's precision depends on its learned full-resolution refinement, which reads the fusion's SGBM
// (docs/training.md): a file replaced by one without it would run, but coarser.
TEST(ShippedModels, DefaultModelCarriesItsLearnedRefinement) {
  const auto loaded = load_model(shipped("mlg_stereo_default.safetensors"));
  ASSERT_TRUE(loaded.refinement) << "models/mlg_stereo_default.safetensors has no learned refinement";
  EXPECT_EQ(loaded.refinement->options().channels, 48);
  EXPECT_EQ(loaded.refinement->options().fold, 2);
  EXPECT_TRUE(loaded.refinement->options().sgbm_input) << "the shipped refinement reads the fusion's SGBM (docs/training.md)";
}

TEST(ShippedModels, LiveModelMatchesHeldOutScenes) {
  expect_matches_held_out_scenes("live", "mlg_stereo_live.safetensors");
}

// The live model is the lighter configuration (2 latent tokens) that stereo_depth.launch runs, with a learned
// refinement of its own (docs/training.md); a copy of the default under its name would not be faster.
TEST(ShippedModels, LiveModelIsTheLighterConfigurationWithItsRefinement) {
  const auto loaded = load_model(shipped("mlg_stereo_live.safetensors"));
  EXPECT_EQ(loaded.model->config().name, "tiny_live");
  EXPECT_EQ(model_config_to_json(loaded.model->config()), model_config_to_json(load_builtin_config("tiny_live")));
  EXPECT_EQ(loaded.model->config().latent_tokens, 2);
  EXPECT_LT(loaded.model->config().latent_tokens, load_builtin_config("tiny_fast").latent_tokens);
  ASSERT_TRUE(loaded.refinement) << "models/mlg_stereo_live.safetensors has no learned refinement";
  EXPECT_EQ(loaded.refinement->options().channels, 48);
  EXPECT_TRUE(loaded.refinement->options().sgbm_input);
}

TEST(ShippedModels, AnUntrainedModelFailsTheSameCheck) {
  // What the test above would see from a file of random weights: the bounds are not loose.
  const auto path = (std::filesystem::temp_directory_path() / "mlg_untrained_tiny_fast.safetensors").string();
  auto model = create_model(load_builtin_config("tiny_fast"), 3);
  save_model(path, model);
  const auto s = score_on_generated_scenes(path);
  std::filesystem::remove(path);
  std::cout << "[ untrained] EPE " << s.epe << " px, bad-3 " << s.bad_3 << " %\n";
  EXPECT_GT(s.epe, 1.5);
  EXPECT_GT(s.bad_3, 10.0);
}

}  // namespace
}  // namespace mlg_stereo
