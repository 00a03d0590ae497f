// The whole network end to end on the tiny configuration, and the model file.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdio>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "mlg_stereo/weights/state_dict.hpp"

using namespace mlg_stereo;

namespace {

MlgStereo tiny_model() {
  static auto config = load_builtin_config("tiny");
  return create_model(config, 7);
}

torch::Tensor image(int64_t h, int64_t w, int64_t seed) {
  torch::manual_seed(seed);
  return torch::rand({1, 3, h, w}) * 255.0;
}

RunSettings settings(int64_t iterations, int64_t max_disparity) {
  RunSettings s;
  s.iterations = iterations;
  s.max_disparity = max_disparity;
  return s;
}

std::string temp_path(const std::string& name) { return testing::TempDir() + "/" + name; }

}  // namespace

TEST(ModelTiny, OddSizesGiveFiniteDisparityAtInputSize) {
  auto model = tiny_model();
  torch::NoGradGuard no_grad;
  for (auto [h, w] : std::vector<std::pair<int64_t, int64_t>>{{97, 131}, {64, 64}, {375, 1242}}) {
    auto out = model->forward(image(h, w, 1), image(h, w, 2), settings(2, 192));
    ASSERT_EQ(out.disparity.sizes(), (std::vector<int64_t>{1, 1, h, w})) << h << "x" << w;
    EXPECT_TRUE(torch::isfinite(out.disparity).all().item<bool>()) << h << "x" << w;
    ASSERT_EQ(out.confidence.sizes(), out.disparity.sizes()) << h << "x" << w;
    EXPECT_GE(out.confidence.min().item<double>(), 0.0);
    EXPECT_LE(out.confidence.max().item<double>(), 1.0);
  }
}

TEST(ModelTiny, DeterministicAndSettingsChangeBetweenCalls) {
  auto model = tiny_model();
  torch::NoGradGuard no_grad;
  auto l = image(96, 160, 3), r = image(96, 160, 4);
  auto a = model->forward(l, r, settings(3, 128));
  auto b = model->forward(l, r, settings(3, 128));
  EXPECT_TRUE(torch::equal(a.disparity, b.disparity));
  auto fewer = model->forward(l, r, settings(1, 128));
  EXPECT_FALSE(torch::allclose(a.disparity, fewer.disparity));
  auto wider = model->forward(l, r, settings(3, 32));
  EXPECT_EQ(a.max_disparity_used, 128);
  EXPECT_EQ(wider.max_disparity_used, 32);
  // Width 160 allows at most 160 / 4 = 40 bins (a multiple of 8): 160 px.
  EXPECT_EQ(model->forward(l, r, settings(1, 768)).max_disparity_used, 160);
  // Width 100 pads to 128: 32 bins, 128 px.
  EXPECT_EQ(model->forward(image(64, 100, 1), image(64, 100, 2), settings(1, 768)).max_disparity_used, 128);
}

TEST(ModelTiny, RejectsBadSettingsAndInputs) {
  auto model = tiny_model();
  torch::NoGradGuard no_grad;
  auto l = image(64, 64, 5);
  EXPECT_THROW(model->forward(l, l, settings(0, 64)), std::invalid_argument);
  EXPECT_THROW(model->forward(l, l, settings(65, 64)), std::invalid_argument);
  EXPECT_THROW(model->forward(l, l, settings(1, 100)), std::invalid_argument);
  EXPECT_THROW(model->forward(image(32, 64, 1), image(32, 64, 1), settings(1, 64)), c10::Error);
  EXPECT_THROW(model->forward(l, image(64, 96, 1), settings(1, 64)), c10::Error);
}

TEST(ModelTiny, TrainingOutputsHaveOnePredictionPerIteration) {
  auto model = tiny_model();
  torch::NoGradGuard no_grad;
  RunSettings s = settings(3, 64);
  s.training_outputs = true;
  auto out = model->forward(image(64, 96, 1), image(64, 96, 2), s);
  ASSERT_EQ(out.iterations.size(), 3u);
  EXPECT_EQ(out.initial.sizes(), out.disparity.sizes());
}

TEST(ModelFile, SaveLoadRoundTripIsBitExact) {
  auto model = tiny_model();
  const auto path = temp_path("tiny_roundtrip.safetensors");
  save_model(path, model, {{"note", "test"}});
  auto loaded = load_model(path);
  EXPECT_EQ(loaded.metadata.at("note"), "test");
  EXPECT_EQ(loaded.model->config().name, "tiny");
  auto a = state_dict(*model), b = state_dict(*loaded.model);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, t] : a) EXPECT_TRUE(torch::equal(t, b.at(name))) << name;
  torch::NoGradGuard no_grad;
  auto l = image(64, 96, 8), r = image(64, 96, 9);
  EXPECT_TRUE(torch::equal(model->forward(l, r, settings(2, 64)).disparity,
                           loaded.model->forward(l, r, settings(2, 64)).disparity));
}

TEST(ModelFile, StrictLoadNamesMissingAndMisshapenTensors) {
  auto model = tiny_model();
  auto tensors = state_dict(*model);
  TensorMap broken;
  for (const auto& [name, t] : tensors) broken[name] = t.detach().clone();
  broken.erase("recurrent_unit.disparity_head.conv1.weight");
  broken["feature_network.fusion.merge.0.bias"] = torch::zeros({3});
  broken["extra.tensor"] = torch::zeros({1});
  const auto path = temp_path("tiny_broken.safetensors");
  save_safetensors(path, broken, {{"format", "mlg_stereo"}, {"format_version", "1"},
                                  {"config", model_config_to_json(model->config())}});
  try {
    load_model(path);
    FAIL() << "expected an error";
  } catch (const std::exception& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("feature_network.fusion.merge.0.bias"), std::string::npos) << msg;
    EXPECT_NE(msg.find("extra.tensor"), std::string::npos) << msg;
  }
}

TEST(ModelFile, RejectsFilesWithoutConfiguration) {
  const auto path = temp_path("plain.safetensors");
  save_safetensors(path, {{"x", torch::zeros({2})}});
  EXPECT_THROW(load_model(path), std::runtime_error);
}

TEST(ModelFile, ImportsAnOfficialLayoutDinov2IntoTheBackbone) {
  auto model = tiny_model();
  const auto& vit = model->config().vit;
  // A DINOv2-shaped checkpoint with the tiny ViT's sizes and recognisable values.
  TensorMap ckpt;
  for (const auto& item : model->feature_network->backbone->named_parameters()) {
    ckpt[item.key()] = torch::full(item.value().sizes(), 0.5f) + torch::rand(item.value().sizes());
  }
  const auto path = temp_path("dinov2_tiny.safetensors");
  save_safetensors(path, ckpt);
  import_dinov2_backbone(model, path);
  for (const auto& item : model->feature_network->backbone->named_parameters()) {
    EXPECT_TRUE(torch::equal(item.value(), ckpt.at(item.key()))) << item.key();
  }
  EXPECT_EQ(vit.pos_grid, 16);
}

TEST(ModelConfigs, SandLMatchTheSpecParameterTotals) {
  torch::NoGradGuard no_grad;
  // architecture.md section 9: 57.8 M (ViT-S) and 341.4 M (ViT-L), within 5%.
  for (auto [name, expected] : std::vector<std::pair<std::string, double>>{{"vits", 57.8e6}, {"vitl", 341.4e6}}) {
    auto model = create_model(load_builtin_config(name));
    const double total = static_cast<double>(parameter_breakdown(model).at("total"));
    EXPECT_NEAR(total / expected, 1.0, 0.05) << name << " has " << total;
  }
}

TEST(ModelConfigs, ConfigJsonRoundTrip) {
  for (const auto& name : builtin_config_names()) {
    auto c = load_builtin_config(name);
    auto again = model_config_from_json(model_config_to_json(c), "round trip");
    EXPECT_EQ(model_config_to_json(again), model_config_to_json(c)) << name;
  }
  EXPECT_THROW(load_builtin_config("nonexistent"), std::runtime_error);
  EXPECT_THROW(model_config_from_json("{\"groups\": 7}", "bad"), std::runtime_error);  // 7 does not divide 128
  EXPECT_THROW(model_config_from_json("{\"patch_stride\": 6}", "bad"), std::runtime_error);  // not a power of two
  const auto old = model_config_from_json("{}", "files before patch_stride and the LGRU widths");
  EXPECT_EQ(old.patch_stride, 8);
  EXPECT_EQ(old.motion_dim, 128);
  EXPECT_EQ(old.motion_branch_dim, 64);
  EXPECT_EQ(old.head_dim, 256);
  EXPECT_THROW(model_config_from_json("{\"motion_dim\": 1}", "bad"), std::runtime_error);  // no room for features
}
