// `mlg_stereo scenes --frames` (a moving camera), `stream` (a sequence played as a live camera) and
// `eval --warm-start`, end to end on a tiny generated sequence.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "cli_test_support.hpp"
#include "mlg_stereo/common/split_list.hpp"

namespace {

namespace fs = std::filesystem;

class StreamCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("mlg_stereo_stream_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    // 12 frames of 160x96, pan 2 px and sideways 0.02 baselines a frame.
    scenes_ = run_cli("scenes --out " + (dir_ / "seq").string() +
                      " --count 1 --size 160x96 --max-disp 24 --seed 7 --frames 12 --pan 2 --lateral 0.02");
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  static std::string sequence() { return (dir_ / "seq" / "scene_000").string(); }
  static inline fs::path dir_;
  static inline CliResult scenes_;
};

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

TEST_F(StreamCli, ScenesWriteTheFramesOfAMovingCamera) {
  ASSERT_EQ(scenes_.code, 0) << scenes_.output;
  EXPECT_NE(scenes_.output.find("12 frames each"), std::string::npos) << scenes_.output;
  for (const char* f : {"frame_0000/im0.png", "frame_0011/disp0GT.pfm", "frame_0011/calib.txt"})
    EXPECT_TRUE(fs::exists(sequence() + "/" + f)) << f;
  EXPECT_EQ(run_cli("scenes --out " + (dir_ / "x").string() + " --pan 3").code, 2);  // --pan needs --frames
}

TEST_F(StreamCli, StreamPlaysAtTheRateDropsWhatItCannotTakeAndScoresEachOutput) {
  ASSERT_EQ(scenes_.code, 0) << scenes_.output;
  const auto out = (dir_ / "stream").string();
  // Random weights (plumbing): at 200 Hz the network cannot keep up, so frames are dropped; SGBM takes most.
  const auto r = run_cli("stream --root " + sequence() + " --config tiny --rate 200 --scale 1 --max-disp 32 "
                         "--iters 2 --alone --warm-start --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("| mlg | 12 |"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("| sgbm | 12 |"), std::string::npos) << r.output;
  const auto rows = lines_of(out + "/mlg_frames.csv");
  ASSERT_GE(rows.size(), 3u) << "header and at least two outputs";
  EXPECT_LT(rows.size(), 13u) << "a 200 Hz stream of a network on the CPU drops frames";
  EXPECT_EQ(rows[0].rfind("frame,latency_ms,match_ms,warm,cold_reason,iterations", 0), 0u) << rows[0];
  EXPECT_NE(rows[1].find("first frame"), std::string::npos) << rows[1];
  // Frames are taken in order, never twice; later ones start warm (a 5 ms gap at 200 Hz is continuous).
  long previous = -1;
  int warm = 0;
  for (size_t i = 1; i < rows.size(); ++i) {
    const long frame = std::stol(rows[i].substr(0, rows[i].find(',')));
    EXPECT_GT(frame, previous) << rows[i];
    previous = frame;
    warm += rows[i].find(",1,\"\",") != std::string::npos ? 1 : 0;
  }
  EXPECT_EQ(warm, static_cast<int>(rows.size()) - 2) << "every output after the first is warm";
  EXPECT_TRUE(fs::exists(out + "/summary.md"));
  // Cold by default (the node's default): no output starts warm.
  const auto cold = run_cli("stream --root " + sequence() + " --backend mlg --config tiny --rate 200 --scale 1 "
                            "--max-disp 32 --iters 1 --out " + out + "_cold");
  ASSERT_EQ(cold.code, 0) << cold.output;
  for (const auto& row : lines_of(out + "_cold/mlg_frames.csv"))
    EXPECT_EQ(row.find(",1,\"\","), std::string::npos) << row;
}

// The stage means printed after the table add up to the matcher's time a frame (the frames' match_ms in the
// csv): each stage counted once, none left out; "match" is the sum of the network's "match/" stages.
TEST_F(StreamCli, StreamPrintsEachStagesMeanAndTheyAddUpToTheMatchersTime) {
  ASSERT_EQ(scenes_.code, 0) << scenes_.output;
  const auto out = (dir_ / "stages").string();
  const auto r = run_cli("stream --root " + sequence() + " --backend mlg --config tiny --rate 5 --scale 1 "
                         "--max-disp 32 --iters 1 --limit 4 --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto at = r.output.find("mlg stages, ms (means over its ");
  ASSERT_NE(at, std::string::npos) << r.output;
  const auto colon = r.output.find(':', at);
  std::map<std::string, double> stages;
  for (const auto& item : mlg_stereo::split_list(r.output.substr(colon + 1, r.output.find('\n', at) - colon - 1), ',')) {
    std::istringstream kv(item);
    std::string name;
    double ms = -1;
    kv >> name >> ms;
    ASSERT_GE(ms, 0.0) << item;
    stages[name] = ms;
  }
  for (const char* stage : {"match", "match/backbone_windows", "match/local_cost_volume", "match/lgru_iterations"})
    EXPECT_EQ(stages.count(stage), 1u) << stage << " in " << r.output;
  double network = 0, all = 0;
  for (const auto& [name, ms] : stages) {
    if (name.rfind("match/", 0) == 0) network += ms;
    if (name != "match") all += ms;
  }
  EXPECT_NEAR(network, stages["match"], 0.05 * stages["match"] + 0.1);
  double match_ms = 0;
  const auto rows = lines_of(out + "/mlg_frames.csv");
  ASSERT_GE(rows.size(), 2u);
  for (size_t i = 1; i < rows.size(); ++i)  // frame,latency_ms,match_ms,...
    match_ms += std::stod(mlg_stereo::split_list(rows[i], ',').at(2)) / static_cast<double>(rows.size() - 1);
  EXPECT_LE(all, 1.02 * match_ms + 0.5) << "stages counted twice";
  EXPECT_GE(all, 0.8 * match_ms) << "stages left out";
}

// Every command's --help lists its options (stream's once printed only its description).
TEST_F(StreamCli, EveryCommandsHelpListsItsOptions) {
  for (const char* command : {"info", "infer", "train", "scenes", "eval", "bench", "stream"}) {
    const CliResult r = run_cli(std::string(command) + " --help");
    EXPECT_EQ(r.code, 0) << command << ": " << r.output;
    EXPECT_NE(r.output.find("show this help"), std::string::npos) << command << " lists no options: " << r.output;
  }
  const CliResult stream = run_cli("stream --help");
  for (const char* option : {"--rate", "--warm-start", "--alone", "--budget-ms", "--dataset"})
    EXPECT_NE(stream.output.find(option), std::string::npos) << option << " in:\n" << stream.output;
}

TEST_F(StreamCli, BadValuesAreRefusedNamingTheOption) {
  auto r = run_cli("stream --root " + sequence() + " --rate 0");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("--rate"), std::string::npos) << r.output;
  r = run_cli("stream --root " + (dir_ / "nowhere").string() + " --backend sgbm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("nowhere"), std::string::npos) << r.output;
  EXPECT_EQ(run_cli("stream --rate 10").code, 2);  // --root missing
}

TEST_F(StreamCli, EvalWarmStartTreatsThePairsAsOneStream) {
  ASSERT_EQ(scenes_.code, 0) << scenes_.output;
  const auto r = run_cli("eval --dataset middeval3 --root " + sequence() + " --backend mlg --config tiny --iters 1 "
                         "--max-disp 32 --limit 3 --warm-start");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("frame_0000: cold (first frame)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame_0001: warm"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame_0002: warm"), std::string::npos) << r.output;
}

}  // namespace
