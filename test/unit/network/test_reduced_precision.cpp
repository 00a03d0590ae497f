// fp16 and bf16 against fp32 on CUDA. Stated tolerance, on the output disparity of a generated 256x128 scene
// (tiny, seed-0 weights, 4 iterations, range 64): mean |d - d_fp32| below 0.05 px for fp16 and 0.2 px for
// bf16 (8 mantissa bits against fp16's 11). Runs only where libtorch sees a CUDA device; says so elsewhere.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/scene_generator.hpp"

namespace mlg_stereo {
namespace {

double mean_difference_in_pixels(torch::ScalarType dtype) {
  SceneGeneratorOptions scene;
  scene.height = 128;
  scene.width = 256;
  scene.max_disparity = 40;
  const StereoSample s = SceneGenerator(scene, 3).sample(0);
  auto model = create_model(load_builtin_config("tiny"), 0);
  model->eval();
  torch::InferenceMode guard;
  RunSettings settings;
  settings.iterations = 4;
  settings.max_disparity = 64;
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

}  // namespace
}  // namespace mlg_stereo
