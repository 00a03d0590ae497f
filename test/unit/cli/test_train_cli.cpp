// `mlg_stereo train` and `bench` through the binary: the folders a run records, and ranges that the help and
// the messages take from common/setting_ranges.hpp.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include <cstdlib>

#include "cli_test_support.hpp"
#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/weights/safetensors.hpp"

namespace {

namespace fs = std::filesystem;
namespace ranges = mlg_stereo::ranges;

std::string iteration_range() {
  return std::to_string(ranges::kMinIterations) + ".." + std::to_string(ranges::kMaxIterations);
}
std::string network_range() {
  return "multiple of " + std::to_string(ranges::kNetworkDisparityStep) + " in " +
         std::to_string(ranges::kMinNetworkDisparity) + ".." + std::to_string(ranges::kMaxNetworkDisparity);
}

// train's --max-disp is the network's range; bench's, as every per-frame command's, the input's search range.
TEST(TrainCli, HelpAndMessagesStateTheSettingRanges) {
  const std::string input_range =
      std::to_string(ranges::kMinDisparityRange) + ".." + std::to_string(ranges::kMaxDisparityRange) + " input px";
  for (const char* command : {"train", "bench"}) {
    const auto r = run_cli(std::string(command) + " --help");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find(iteration_range()), std::string::npos) << command << ": " << r.output;
    const std::string range = std::string(command) == "train" ? network_range() : input_range;
    EXPECT_NE(r.output.find(range), std::string::npos) << command << ": " << r.output;
  }
  auto r = run_cli("bench --iters " + std::to_string(ranges::kMaxIterations + 1) + " --no-sgbm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("--iters: expected " + iteration_range()), std::string::npos) << r.output;
  r = run_cli("bench --max-disp " + std::to_string(ranges::kMinDisparityRange - 1) + " --no-sgbm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("--max-disp must be in " + std::to_string(ranges::kMinDisparityRange) + ".." +
                          std::to_string(ranges::kMaxDisparityRange)),
            std::string::npos)
      << r.output;
  const auto out = fs::temp_directory_path() / ("mlg_stereo_train_ranges_" + std::to_string(::getpid()));
  r = run_cli("train --output " + out.string() + " --max-disp " +
              std::to_string(ranges::kMaxNetworkDisparity + ranges::kNetworkDisparityStep));
  std::error_code ec;
  fs::remove_all(out, ec);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("--max-disp must be in " + std::to_string(ranges::kMinNetworkDisparity) + ".." +
                          std::to_string(ranges::kMaxNetworkDisparity)),
            std::string::npos)
      << r.output;
}

// Distillation through the command line: a configuration of its own started from a model file's tensors, the
// file's disparity as teacher (its loss in the log), the teacher recorded and loaded again on --resume, and the
// refusals that name what is wrong.
TEST(TrainCli, DistilsAModelFileIntoAnotherConfiguration) {
  const auto dir = fs::temp_directory_path() / ("mlg_stereo_train_distil_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string common = " --batch 1 --crop 128x64 --scene 160x80 --scene-max-disp 16 --iters 2 --max-disp 64"
                             " --threads 1";
  const auto teacher = (dir / "teacher").string(), student = (dir / "student").string();
  auto r = run_cli("train --output " + teacher + " --config tiny --steps 1" + common);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto model = teacher + "/model.safetensors";
  r = run_cli("train --output " + student + " --config tiny_fast --init-model " + model + " --teacher " + model +
              " --teacher-iters 2 --steps 2 --stop-after 1" + common);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("initialised tiny_fast from " + model + ": "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" sliced to fit, "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("teacher/model.safetensors (tiny), 2 iterations, weight 1"), std::string::npos) << r.output;
  const auto options = mlg_stereo::parse_json(
      mlg_stereo::load_safetensors(student + "/checkpoint.safetensors").metadata.at("trainer_options"));
  EXPECT_EQ(options.at("teacher_iterations").as_int(), 2);
  EXPECT_NE(options.at("teacher").as_string().find("teacher/model.safetensors"), std::string::npos);
  r = run_cli("train --output " + student + " --resume --threads 1");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("teacher/model.safetensors (tiny), 2 iterations"), std::string::npos) << r.output;
  std::ifstream log(student + "/train_log.csv");
  std::string header, row;
  std::getline(log, header);
  EXPECT_NE(header.find(",loss_teacher,teacher_epe,skip_reason"), std::string::npos) << header;
  int rows = 0;
  while (std::getline(log, row)) {
    ++rows;
    // teacher_epe: the second column from the end (skip_reason, empty here, is the last).
    const auto last = row.rfind(','), before = row.rfind(',', last - 1);
    EXPECT_GT(std::stod(row.substr(before + 1, last - before - 1)), 0.0) << row;
  }
  EXPECT_EQ(rows, 2);
  r = run_cli("train --output " + (dir / "bad").string() + " --teacher " + (dir / "missing.safetensors").string() +
              " --steps 1" + common);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("missing.safetensors"), std::string::npos) << r.output;
  r = run_cli("train --output " + (dir / "bad2").string() + " --teacher-iters 3 --steps 1" + common);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--teacher-iters and --teacher-weight need --teacher"), std::string::npos) << r.output;
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// Photo textures need OpenCV to be read (a libtorch-only build refuses --textures).
#ifdef MLG_STEREO_HAVE_OPENCV
class TrainRecordsPaths : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mlg_stereo_train_paths_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

// A texture folder given as an absolute path is recorded as a path that means the same on another machine,
// never as a walk out of the working folder: here, inside the home folder, as "~/textures", in the checkpoint,
// the model file and the summary (a dataset folder there too); and the run resumes from it.
TEST_F(TrainRecordsPaths, AbsoluteTextureFolderIsRecordedWithoutClimbingOutOfTheWorkingFolder) {
  const char* saved = std::getenv("HOME");
  const std::string home = saved ? saved : "";
  ::setenv("HOME", dir_.c_str(), 1);  // the binary's home folder: dir_
  const auto textures = (dir_ / "textures").string();
  auto r = run_cli("scenes --out " + textures + " --count 1 --size 160x96 --max-disp 16 --seed 3");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto run = (dir_ / "run").string();
  const std::string options = " --batch 1 --crop 128x64 --scene 160x80 --scene-max-disp 16 --iters 2 --max-disp 64"
                              " --threads 1 --realistic-scenes --textures " + textures + "/ --dataset middeval3:" +
                              textures;
  r = run_cli("train --output " + run + " --steps 2 --stop-after 1" + options);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* file : {"checkpoint.safetensors", "model.safetensors"}) {
    const auto meta = mlg_stereo::load_safetensors(run + "/" + file).metadata;
    const auto recorded = mlg_stereo::parse_json(meta.at("trainer_options")).at("scene_textures").as_array();
    ASSERT_EQ(recorded.size(), 1u) << file;
    EXPECT_EQ(recorded[0].as_string(), "~/textures") << file;
  }
  const auto data = mlg_stereo::load_json_file(run + "/summary.json").at("data").as_string();
  EXPECT_NE(data.find("photo textures from ~/textures ("), std::string::npos) << data;
  EXPECT_NE(data.find("middeval3 ~/textures ("), std::string::npos) << data;  // a dataset folder too
  EXPECT_EQ(data.find(dir_.string()), std::string::npos) << data;
  EXPECT_EQ(data.find("../"), std::string::npos) << data;
  r = run_cli("train --output " + run + " --resume --threads 1");
  if (saved) ::setenv("HOME", home.c_str(), 1);
  else ::unsetenv("HOME");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("at step 2/2"), std::string::npos) << r.output;
}
#endif

}  // namespace
