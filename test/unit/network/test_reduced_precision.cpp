// fp16 and bf16 against fp32 on CUDA, and the CPU's bf16 feature network (RunSettings::bf16_features)
// against fp32 on the CPU. Stated tolerance, on the output disparity of a generated 256x128 scene (tiny,
// seed-0 weights, 4 iterations, range 64): mean |d - d_fp32| below 0.05 px for fp16 and 0.2 px for bf16
// (8 mantissa bits against fp16's 11). The CUDA case runs only where libtorch sees a CUDA device, the CPU
// case only on CPUs with AVX512-BF16; each says so elsewhere.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/cpu_autocast.hpp"
#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/scene_generator.hpp"

namespace mlg_stereo {
namespace {

StereoSample scene_256x128() {
  SceneGeneratorOptions scene;
  scene.height = 128;
  scene.width = 256;
  scene.max_disparity = 40;
  return SceneGenerator(scene, 3).sample(0);
}

// tiny with seed-0 weights in eval mode, and the settings both comparisons run at.
MlgStereo tiny_model() {
  auto model = create_model(load_builtin_config("tiny"), 0);
  model->eval();
  return model;
}

RunSettings four_iterations_range_64() {
  RunSettings settings;
  settings.iterations = 4;
  settings.max_disparity = 64;
  return settings;
}

double mean_difference_in_pixels(torch::ScalarType dtype) {
  const StereoSample s = scene_256x128();
  auto model = tiny_model();
  torch::InferenceMode guard;
  const RunSettings settings = four_iterations_range_64();
  auto run = [&](torch::ScalarType t) {
    model->to(torch::kCUDA, t);
    const auto l = s.left.unsqueeze(0).to(torch::kCUDA, t), r = s.right.unsqueeze(0).to(torch::kCUDA, t);
    return model->forward(l, r, settings).disparity.to(torch::kCPU, torch::kFloat32);
  };
  const auto reference = run(torch::kFloat32);
  const auto reduced = run(dtype);
  EXPECT_TRUE(torch::isfinite(reduced).all().item<bool>());
  return (reduced - reference).abs().mean().item<double>();
}

TEST(ReducedPrecision, Fp16AndBf16StayCloseToFp32OnCuda) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device visible to libtorch: fp16/bf16 not compared";
  EXPECT_LT(mean_difference_in_pixels(torch::kFloat16), 0.05);
  EXPECT_LT(mean_difference_in_pixels(torch::kBFloat16), 0.2);
}

TEST(ReducedPrecision, CpuBf16FeatureNetworkStaysCloseToFp32) {
  if (!cpu_runs_bf16()) GTEST_SKIP() << "this CPU has no AVX512-BF16 (or libtorch no oneDNN): bf16 features not compared";
  const StereoSample s = scene_256x128();
  auto model = tiny_model();
  torch::InferenceMode guard;
  RunSettings settings = four_iterations_range_64();
  const auto l = s.left.unsqueeze(0), r = s.right.unsqueeze(0);
  const auto reference = model->forward(l, r, settings).disparity;
  settings.bf16_features = true;
  const auto features = model->forward(l, r, settings).disparity;
  EXPECT_EQ(features.scalar_type(), torch::kFloat32) << "the disparity stays fp32";
  EXPECT_TRUE(torch::isfinite(features).all().item<bool>());
  const double mean = (features - reference).abs().mean().item<double>();
  EXPECT_LT(mean, 0.2) << "mean |d_bf16 - d_fp32| px";
  EXPECT_GT(mean, 0.0) << "the feature network did not run in bf16";
  // The autocast ends with the feature network: a plain convolution after the pass runs in fp32 again.
  EXPECT_EQ(torch::conv2d(l, torch::ones({1, 3, 1, 1})).scalar_type(), torch::kFloat32);
}

}  // namespace
}  // namespace mlg_stereo
