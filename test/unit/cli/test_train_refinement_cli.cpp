// `mlg_stereo train-refinement`: a tiny run stops, resumes and writes a model file that `info` describes and
// the mlg backend runs (its output differs from the same file with --no-learned-refinement), and its errors
// name the option, file or folder at fault.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "../test_support.hpp"
#include "cli_test_support.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kShipped = std::string(MLG_SOURCE_DIR) + "/models/mlg_stereo_default.safetensors";

TEST(TrainRefinementCli, StopsResumesAndWritesAModelTheBackendRuns) {
  if (!fs::exists(kShipped)) GTEST_SKIP() << kShipped << " is absent";
  const mlg_stereo::test::ScratchDir dir;
  const auto scenes = dir.file("scenes"), run = dir.file("run");
  ASSERT_EQ(run_cli("scenes --out " + scenes + " --count 2 --size 128x96 --max-disp 16 --seed 3").code, 0);
  const std::string train = "train-refinement --model " + kShipped + " --output " + run + " --dataset middeval3:" +
                            scenes + " --steps 4 --channels 4 --crop 32 --threads 2 --checkpoint-every 1";
  auto r = run_cli(train + " --stop-after 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("2 pairs with ground truth"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("stopped at step 2"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(run + "/model.safetensors"));
  r = run_cli(train + " --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("at step 2"), std::string::npos) << r.output;
  ASSERT_TRUE(fs::exists(run + "/model.safetensors")) << r.output;

  r = run_cli("info --model " + run + "/model.safetensors");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("learned full-resolution refinement:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(4 channels, fold 2"), std::string::npos) << r.output;

  const std::string infer = "infer --model " + run + "/model.safetensors --left " + scenes + "/scene_000/im0.png" +
                            " --right " + scenes + "/scene_000/im1.png --iters 2 --max-disp 16 --threads 2 --out ";
  ASSERT_EQ(run_cli(infer + dir.file("with")).code, 0);
  ASSERT_EQ(run_cli(infer + dir.file("without") + " --no-learned-refinement").code, 0);
  EXPECT_NE(mlg_stereo::test::read_file(dir.file("with/disparity.pfm")),
            mlg_stereo::test::read_file(dir.file("without/disparity.pfm")));
}

// The estimates the refinement learns to correct are infer's output at the settings given (here the live
// settings' one iteration), the learned refinement left out: the same file to the byte as infer writes.
TEST(TrainRefinementCli, EstimatesAreInfersOutputAtTheSettingsGiven) {
  if (!fs::exists(kShipped)) GTEST_SKIP() << kShipped << " is absent";
  const mlg_stereo::test::ScratchDir dir;
  const auto scenes = dir.file("scenes"), run = dir.file("run");
  ASSERT_EQ(run_cli("scenes --out " + scenes + " --count 1 --size 128x96 --max-disp 16 --seed 5").code, 0);
  auto r = run_cli("train-refinement --model " + kShipped + " --output " + run + " --dataset middeval3:" + scenes +
                   " --steps 2 --stop-after 1 --channels 4 --crop 32 --threads 2 --iters 1 --refine 0");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string infer = "infer --model " + kShipped + " --left " + scenes + "/scene_000/im0.png --right " + scenes +
                            "/scene_000/im1.png --max-disp 16 --threads 2 --no-learned-refinement --refine 0 --out ";
  ASSERT_EQ(run_cli(infer + dir.file("one") + " --iters 1").code, 0);
  ASSERT_EQ(run_cli(infer + dir.file("eight") + " --iters 8").code, 0);
  const auto estimate = mlg_stereo::test::read_file(run + "/estimates/00000.pfm");
  EXPECT_EQ(estimate, mlg_stereo::test::read_file(dir.file("one/disparity.pfm")));
  EXPECT_NE(estimate, mlg_stereo::test::read_file(dir.file("eight/disparity.pfm")));
  r = run_cli("train-refinement --model " + kShipped + " --output " + dir.file("bad") + " --dataset middeval3:" +
              scenes + " --iters 0");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("--iters"), std::string::npos) << r.output;
}

TEST(TrainRefinementCli, ErrorsNameTheOptionFileOrFolder) {
  const mlg_stereo::test::ScratchDir dir;
  auto r = run_cli("train-refinement --model " + kShipped + " --output " + dir.file("run"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--dataset"), std::string::npos) << r.output;
  r = run_cli("train-refinement --model " + dir.file("absent.safetensors") + " --output " + dir.file("run") +
              " --dataset middeval3:" + dir.file("none"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("absent.safetensors"), std::string::npos) << r.output;
  if (!fs::exists(kShipped)) return;
  r = run_cli("train-refinement --model " + kShipped + " --output " + dir.file("run") + " --dataset middeval3:" +
              dir.file("none"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find(dir.file("none")), std::string::npos) << r.output;
  r = run_cli("train-refinement --model " + kShipped + " --output " + dir.file("run") + " --dataset middeval3:" +
              dir.file("none") + " --fold 9");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("--fold"), std::string::npos) << r.output;
}

}  // namespace
