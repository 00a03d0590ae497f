// `mlg_stereo train`, `eval` and `bench` end to end through the binary: outputs, resume, and error paths.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#ifdef MLG_STEREO_HAVE_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#endif

#include "cli_test_support.hpp"
#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/weights/safetensors.hpp"

namespace {

namespace fs = std::filesystem;

class ToolCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("mlg_stereo_tools_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

size_t csv_rows(const std::string& path) {
  std::ifstream in(path);
  size_t rows = 0;
  for (std::string line; std::getline(in, line);) rows += line.empty() ? 0 : 1;
  return rows == 0 ? 0 : rows - 1;  // minus the header
}

const std::string kSmallRun =
    " --steps 3 --batch 1 --crop 128x64 --scene 160x80 --scene-max-disp 16 --iters 2 --max-disp 64 --threads 1";

TEST_F(ToolCli, TrainCheckpointsAndResumes) {
  const auto run = file("run");
  auto r = run_cli("train --output " + run + kSmallRun + " --checkpoint-every 1 --stop-after 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("stopped at step 2/3"), std::string::npos) << r.output;
  for (const char* f : {"checkpoint.safetensors", "model.safetensors", "train_log.csv", "summary.json"}) {
    EXPECT_TRUE(fs::exists(fs::path(run) / f)) << f;
  }
  EXPECT_EQ(csv_rows(run + "/train_log.csv"), 2u);

  r = run_cli("train --output " + run + " --resume --threads 1");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("resuming"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("at step 3/3"), std::string::npos) << r.output;
  EXPECT_EQ(csv_rows(run + "/train_log.csv"), 3u);
  const auto summary = mlg_stereo::load_json_file(run + "/summary.json");
  EXPECT_EQ(summary.at("next_step").as_int(), 3);
  EXPECT_GT(summary.at("mean_loss_last_steps").as_number(), 0.0);

  // The exported model is a runnable model file; it records the scenes' range as its trained range, and the
  // loss supervises the network's whole range (--max-disp 64), not a fixed 192.
  r = run_cli("info --model " + run + "/model.safetensors");
  EXPECT_EQ(r.code, 0) << r.output;
  const auto meta = mlg_stereo::load_safetensors(run + "/model.safetensors").metadata;
  EXPECT_EQ(meta.at("trained_max_disparity"), "16");
  const auto options = mlg_stereo::parse_json(meta.at("trainer_options"));
  EXPECT_EQ(options.at("max_disparity").as_int(), 64);
  EXPECT_DOUBLE_EQ(options.at("loss_max_disparity").as_number(), 64.0);
}

TEST_F(ToolCli, TrainErrorsNameTheProblem) {
  const auto run = file("run");
  ASSERT_EQ(run_cli("train --output " + run + kSmallRun + " --stop-after 1").code, 0);
  auto r = run_cli("train --output " + run + kSmallRun);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("checkpoint.safetensors exists"), std::string::npos) << r.output;
  r = run_cli("train --output " + run + " --resume --batch 4");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--batch is fixed by the checkpoint"), std::string::npos) << r.output;
  r = run_cli("train --output " + file("none") + " --resume");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("no checkpoint to resume from"), std::string::npos) << r.output;
  r = run_cli("train --output " + file("x") + " --crop 10x10");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("--crop"), std::string::npos) << r.output;
  r = run_cli("train --output " + file("y") + kSmallRun + " --dataset nosuchkind:/tmp");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("nosuchkind"), std::string::npos) << r.output;
  r = run_cli("train --steps 3");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--output"), std::string::npos) << r.output;
}

// eval reads images: it exists only where OpenCV does (a libtorch-only build has train, bench and info).
#ifdef MLG_STEREO_HAVE_OPENCV
// A KITTI 2015 folder whose one pair has no valid ground truth (0 everywhere), mixed in turn with the scenes:
// every odd step skips. The log and the summary count it, and --max-skipped ends the run with an error.
TEST_F(ToolCli, TrainCountsSkippedStepsAndStopsAfterTooManyInARow) {
  const fs::path kitti = file("kitti");
  for (const char* d : {"image_2", "image_3", "disp_occ_0"}) fs::create_directories(kitti / d);
  cv::Mat image(96, 160, CV_8UC3);
  cv::randu(image, 0, 255);
  ASSERT_TRUE(cv::imwrite((kitti / "image_2/000000_10.png").string(), image));
  ASSERT_TRUE(cv::imwrite((kitti / "image_3/000000_10.png").string(), image));
  ASSERT_TRUE(cv::imwrite((kitti / "disp_occ_0/000000_10.png").string(), cv::Mat::zeros(96, 160, CV_16UC1)));
  const std::string data = " --dataset kitti2015:" + kitti.string();

  const auto run = file("run");
  auto r = run_cli("train --output " + run + kSmallRun + data);
  ASSERT_EQ(r.code, 0) << r.output;
  auto summary = mlg_stereo::load_json_file(run + "/summary.json");
  EXPECT_EQ(summary.at("skipped_steps_this_run").as_int(), 1);  // step 1 of 0..2
  std::ifstream log(run + "/train_log.csv");
  std::vector<std::string> rows;
  for (std::string line; std::getline(log, line);) rows.push_back(line);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_NE(rows[0].find(",skipped,"), std::string::npos) << rows[0];
  EXPECT_NE(rows[2].find(",1,"), std::string::npos) << rows[2];
  EXPECT_EQ(rows[2].substr(rows[2].size() - 15), ",no valid pixel") << rows[2];
  EXPECT_EQ(rows[3].back(), ',') << "no reason where the step was taken: " << rows[3];

  const auto stopped = file("stopped");
  r = run_cli("train --output " + stopped + kSmallRun + data + " --max-skipped 1");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("1 consecutive steps skipped (the last, step 1: no valid pixel); stopped instead of training "
                          "on nothing"), std::string::npos) << r.output;
  summary = mlg_stereo::load_json_file(stopped + "/summary.json");
  EXPECT_EQ(summary.at("next_step").as_int(), 2);
  EXPECT_NE(summary.at("stopped_because").as_string().find("no valid pixel"), std::string::npos);
  EXPECT_TRUE(fs::exists(fs::path(stopped) / "checkpoint.safetensors")) << "the run can be resumed after a fix";
  EXPECT_EQ(run_cli("train --output " + file("bad") + kSmallRun + " --max-skipped 0").code, 1);
}

std::string middlebury2001() {
  const std::string root = std::string(MLG_SHARED_DIR) + "/data/middlebury2001";
  return fs::exists(root + "/datasets.xml") ? root : "";
}

TEST_F(ToolCli, EvalSgbmOnMiddlebury2001CountsHolesAsErrors) {
  const auto root = middlebury2001();
  if (root.empty()) GTEST_SKIP() << "../shared/data/middlebury2001 is absent (fresh clone): no real pairs to evaluate";
  const auto out = file("eval");
  // Range 32 covers these scenes (largest ground truth 20.1 px) and keeps OpenCV's invalid left band narrow.
  const auto r = run_cli("eval --dataset middlebury2001 --root " + root + " --backend sgbm --max-disp 32 --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("| **mean of 6** | sgbm |"), std::string::npos) << r.output;
  const auto j = mlg_stereo::load_json_file(out + "/results.json");
  const auto& mean = j.at("backends").at("sgbm").at("mean");
  // SGBM leaves holes (at least its invalid left band, 32 of ~430 columns) and they count as errors, so
  // bad-2 is at least the hole percentage; where it predicts, these easy scenes are mostly right.
  const double holes = 100.0 * (1.0 - mean.at("density").as_number());
  EXPECT_GT(holes, 100.0 * 32 / 435);
  EXPECT_GE(mean.at("bad_2").as_number(), holes - 1e-9);
  EXPECT_LT(mean.at("bad_2").as_number(), holes + 5.0);
  EXPECT_LT(mean.at("epe").as_number(), 1.0);
  EXPECT_EQ(j.at("backends").at("sgbm").at("pairs").size(), 6u);
  EXPECT_TRUE(fs::exists(out + "/results.md"));
  EXPECT_TRUE(fs::exists(out + "/error_maps/sgbm/tsukuba_error.png"));
  EXPECT_TRUE(fs::exists(out + "/error_maps/sgbm/venus_disparity.png"));
}

// Generated scenes written by `scenes` read back as a MiddEval3 tree with exact ground truth (SGBM on them
// is mostly right), and a sequence without ground truth gets the photometric measures.
TEST_F(ToolCli, ScenesEvaluateWithTruthAndSequencesWithout) {
  const auto scenes = file("scenes");
  auto r = run_cli("scenes --out " + scenes + " --count 2 --size 160x96 --max-disp 24 --seed 5");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"im0.png", "im1.png", "disp0GT.pfm", "mask0nocc.png", "calib.txt"})
    EXPECT_TRUE(fs::exists(scenes + "/scene_001/" + f)) << f;
  r = run_cli("eval --dataset middeval3 --root " + scenes + " --backend sgbm --max-disp 32 --out " + file("ev"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = mlg_stereo::load_json_file(file("ev") + "/results.json");
  // Ground truth read back upside down or shifted would put SGBM near the range mean (about 8 px) off.
  EXPECT_LT(j.at("backends").at("sgbm").at("mean_nonocc").at("epe").as_number(), 3.0);
  // The same images as a sequence: no ground truth, so photometric error and left-right consistency.
  fs::create_directories(file("seq/left"));
  fs::create_directories(file("seq/right"));
  fs::copy_file(scenes + "/scene_000/im0.png", file("seq/left/a.png"));
  fs::copy_file(scenes + "/scene_000/im1.png", file("seq/right/a.png"));
  r = run_cli("eval --dataset sequence --root " + file("seq") + " --backend sgbm --max-disp 32 --out " + file("ev2"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("## Pairs without ground truth"), std::string::npos) << r.output;
  const auto pair = mlg_stereo::load_json_file(file("ev2") + "/results.json").at("backends").at("sgbm").at("pairs").as_array().at(0);
  EXPECT_LT(pair.at("photometric_error").as_number(), 20.0);
  EXPECT_GT(pair.at("lr_consistency").as_number(), 30.0);
  EXPECT_EQ(run_cli("scenes --out " + scenes + " --textures " + file("nowhere")).code, 2);  // needs --realistic
}

// Without --max-disp each pair gets its own range (the scenes' calib.txt ndisp, rounded up to 16); the pixels
// SGBM answers (the first preset's, OpenCV's recommended settings) and each preset's filled baseline are
// scored beside the usual sets, and agree with the holes count.
TEST_F(ToolCli, EvalGivesEachPairItsRangeAndScoresWhereSgbmAnswers) {
  const auto scenes = file("scenes");
  ASSERT_EQ(run_cli("scenes --out " + scenes + " --count 2 --size 160x96 --max-disp 24 --seed 5").code, 0);
  std::ofstream(scenes + "/scene_001/calib.txt") << "ndisp=40\n";
  const auto r = run_cli("eval --dataset middeval3 --root " + scenes + " --backend sgbm --out " + file("ev"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("## Pixels SGBM answers"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("| scene_001 | sgbm | 48 |"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("| scene_001 | sgbm-opencv | 48 |"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("sgbm+sgbm"), std::string::npos) << "no network column, so no network-filled baseline";
  const auto j = mlg_stereo::load_json_file(file("ev") + "/results.json");
  EXPECT_EQ(j.at("given_range").as_number(), 0);
  EXPECT_EQ(j.at("sgbm_reference").as_string(), "opencv");
  EXPECT_TRUE(j.at("backends").contains("sgbm filled"));
  const auto& sgbm = j.at("backends").at("sgbm-opencv").at("pairs").as_array();
  const auto& filled = j.at("backends").at("sgbm-opencv filled").at("pairs").as_array();
  ASSERT_EQ(sgbm.size(), 2u);
  EXPECT_EQ(sgbm[0].at("range").as_number(), 32);  // ndisp 24
  EXPECT_EQ(sgbm[1].at("range").as_number(), 48);  // ndisp 40
  for (size_t i = 0; i < 2; ++i) {
    const auto &all = sgbm[i].at("all"), &answers = sgbm[i].at("sgbm_answers");
    EXPECT_DOUBLE_EQ(answers.at("density").as_number(), 1.0);
    // Holes are errors: bad-2 over all pixels = (bad answered pixels + every hole) / all pixels.
    const double n_all = all.at("evaluated_pixels").as_number(), n_answers = answers.at("evaluated_pixels").as_number();
    EXPECT_LT(n_answers, n_all) << "SGBM leaves its left band empty";
    EXPECT_NEAR(all.at("bad_2").as_number() * n_all,
                answers.at("bad_2").as_number() * n_answers + 100.0 * (n_all - n_answers), 1e-6 * n_all);
    // Filling changes only the holes: where SGBM answers, the baseline is SGBM.
    EXPECT_DOUBLE_EQ(filled[i].at("all").at("density").as_number(), 1.0);
    EXPECT_DOUBLE_EQ(filled[i].at("sgbm_answers").at("epe").as_number(), answers.at("epe").as_number());
    EXPECT_DOUBLE_EQ(filled[i].at("sgbm_answers").at("bad_2").as_number(), answers.at("bad_2").as_number());
  }
}

TEST_F(ToolCli, EvalRunsBackendsSideBySideAndRejectsBadValues) {
  const auto root = middlebury2001();
  if (root.empty()) GTEST_SKIP() << "../shared/data/middlebury2001 is absent (fresh clone): no real pairs to evaluate";
  auto r = run_cli("eval --dataset middlebury2001 --root " + root +
                   " --backend mlg,sgbm --config tiny --iters 1 --max-disp 64 --pairs tsukuba --threads 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("| tsukuba | mlg |"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("| tsukuba | sgbm |"), std::string::npos) << r.output;
  r = run_cli("eval --dataset middlebury2001 --root " + root + " --backend sgbm --pairs nosuch");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("nosuch"), std::string::npos) << r.output;
  r = run_cli("eval --dataset middlebury2001 --root " + root + " --backend elas");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("elas"), std::string::npos) << r.output;
  r = run_cli("eval --dataset nosuch --root " + root);
  EXPECT_EQ(r.code, 1);
  r = run_cli("eval --dataset middlebury2001 --root " + file("missing") + " --backend sgbm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("missing"), std::string::npos) << r.output;
}

#endif  // MLG_STEREO_HAVE_OPENCV

// Every command checks --device and --precision alike, with one message naming the option and the values.
TEST_F(ToolCli, ComputeOptionsAreCheckedAlikeByEveryCommand) {
  std::vector<std::string> commands = {"bench --config tiny --size 64x64 --runs 1", "train --output " + file("t")};
#ifdef MLG_STEREO_HAVE_OPENCV
  commands.push_back("eval --dataset middeval3 --root " + file("nowhere"));
  commands.push_back("infer --left a.png --right b.png --out " + file("i"));
#endif
  for (const auto& command : commands) {
    auto r = run_cli(command + " --precision fp8");
    EXPECT_EQ(r.code, 1) << command << "\n" << r.output;
    EXPECT_NE(r.output.find("--precision: unknown value 'fp8' (allowed: auto, fp32, fp16, bf16)"), std::string::npos)
        << command << "\n" << r.output;
    r = run_cli(command + " --precision fp16");
    EXPECT_NE(r.output.find("--precision fp16 needs --device cuda"), std::string::npos) << command << "\n" << r.output;
    if (!mlg_stereo::cpu_runs_bf16()) {
      r = run_cli(command + " --precision bf16");
      EXPECT_NE(r.output.find("--precision bf16 needs --device cuda or a CPU with AVX512-BF16"), std::string::npos)
          << command << "\n" << r.output;
    }
    r = run_cli(command + " --device gpu0");
    EXPECT_NE(r.output.find("--device: unknown value 'gpu0' (allowed: cpu, cuda, cuda:N)"), std::string::npos)
        << command << "\n" << r.output;
  }
}

// Without --model or --config bench times what infer runs: the shipped default model.
TEST_F(ToolCli, BenchTimesTheShippedDefaultModelUnlessTold) {
  const std::string shipped = std::string(MLG_SOURCE_DIR) + "/models/mlg_stereo_default.safetensors";
  if (!std::filesystem::exists(shipped)) GTEST_SKIP() << shipped << " is absent";
  auto r = run_cli("bench --size 64x64 --iters 1 --runs 1 --no-sgbm --threads 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("tiny_fast (" ), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("mlg_stereo_default.safetensors"), std::string::npos) << r.output;
  r = run_cli("bench --config tiny --size 64x64 --iters 1 --runs 1 --no-sgbm --threads 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("mlg_stereo_default.safetensors"), std::string::npos) << r.output;
}

TEST_F(ToolCli, BenchReportsEveryStageAndTheSgbmRatio) {
  const auto json = file("bench.json");
  const auto r = run_cli("bench --config tiny --size 128x96 --iters 1 --iters 2 --runs 1 --threads 2 --json " + json);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = mlg_stereo::load_json_file(json);
  const auto& cases = j.at("cases");
  ASSERT_EQ(cases.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const auto& c = cases.at(i);
    EXPECT_EQ(c.at("width").as_int(), 128);
    EXPECT_EQ(c.at("height").as_int(), 96);
    EXPECT_EQ(c.at("iterations").as_int(), static_cast<int64_t>(i + 1));
    EXPECT_EQ(c.at("device").as_string(), "cpu");
    EXPECT_EQ(c.at("precision").as_string(), "auto");
    EXPECT_EQ(c.at("precision_ran").as_string(), mlg_stereo::cpu_runs_bf16() ? "bf16 features" : "fp32");
    for (const char* stage : {"backbone_windows", "backbone_full_image", "fusion_and_heads", "local_cost_volume",
                              "initial_disparity", "global_cost_volume", "lgru_prepare", "lgru_iterations",
                              "upsampling"}) {
      ASSERT_TRUE(c.at("stages_ms").contains(stage)) << stage;
    }
#ifdef MLG_STEREO_HAVE_OPENCV
    EXPECT_TRUE(c.at("stages_ms").contains("band_refinement"));  // the stages after the network
    EXPECT_TRUE(c.at("stages_ms").contains("sgbm_fusion"));  // (no learned refinement in a random config)
#endif
    // The stages partition the pass, the stages after the network included (lgru_per_iteration is a quotient).
    double sum = 0;
    for (const auto& [stage, ms] : c.at("stages_ms").as_object()) {
      if (stage != "lgru_per_iteration") sum += ms.as_number();
    }
    const double total = c.at("total_ms").as_number();
    EXPECT_NEAR(sum, total, 0.1 * total + 2.0);
#ifdef MLG_STEREO_HAVE_OPENCV
    EXPECT_NEAR(c.at("ratio_vs_sgbm").as_number(), total / c.at("sgbm_ms").as_number(), 1e-6);
#else
    EXPECT_TRUE(c.at("sgbm_ms").is_null()) << "no SGBM without OpenCV";
#endif
    EXPECT_GT(c.at("peak_memory_mb").as_number(), 10.0);
  }
  const auto bad = run_cli("bench --size 12x12");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find("--size"), std::string::npos) << bad.output;
  const auto trailing = run_cli("bench --size 640x480px");  // not silently read as 640x480
  EXPECT_EQ(trailing.code, 1);
  EXPECT_NE(trailing.output.find("640x480px"), std::string::npos) << trailing.output;
  EXPECT_EQ(run_cli("bench --precision fp16").code, 1);
}

// --flops: the counted operations partition over the stages, the stages before the iterations cost the same
// whatever the iteration count, and each iteration costs the same.
TEST_F(ToolCli, BenchCountsEachStagesOperations) {
  const auto json = file("bench_flops.json");
  const auto r = run_cli("bench --config tiny --size 128x96 --iters 1 --iters 2 --runs 1 --no-sgbm --flops --json " + json);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("GFLOP/s"), std::string::npos) << r.output;
  const auto j = mlg_stereo::load_json_file(json);
  const auto& cases = j.at("cases");
  ASSERT_EQ(cases.size(), 2u);
  const char* const stages[] = {"backbone_windows", "backbone_full_image", "fusion_and_heads", "local_cost_volume",
                                "initial_disparity", "global_cost_volume", "lgru_prepare", "lgru_iterations",
                                "upsampling"};
  std::vector<double> per_case_before_iterations;
  for (size_t i = 0; i < 2; ++i) {
    const auto& g = cases.at(i).at("stages_gflop");
    double sum = 0, before = 0;
    for (const char* stage : stages) {
      ASSERT_TRUE(g.contains(stage)) << stage;
      const double v = g.at(stage).as_number();
      EXPECT_GE(v, 0.0) << stage;
      sum += v;
      if (std::string(stage) != "lgru_iterations" && std::string(stage) != "upsampling") before += v;
    }
    EXPECT_GT(g.at("lgru_iterations").as_number(), 0.0);
    EXPECT_GT(g.at("fusion_and_heads").as_number(), 0.0);
    EXPECT_NEAR(sum, g.at("total").as_number(), 1e-6 * sum);
    EXPECT_NEAR(g.at("lgru_per_iteration").as_number() * static_cast<double>(i + 1), g.at("lgru_iterations").as_number(),
                1e-9);
    per_case_before_iterations.push_back(before);
  }
  EXPECT_NEAR(per_case_before_iterations[0], per_case_before_iterations[1], 1e-9 * per_case_before_iterations[0]);
  const auto& one = cases.at(0).at("stages_gflop"), &two = cases.at(1).at("stages_gflop");
  EXPECT_NEAR(two.at("lgru_iterations").as_number(), 2 * one.at("lgru_iterations").as_number(),
              1e-9 * two.at("lgru_iterations").as_number());
}

}  // namespace
