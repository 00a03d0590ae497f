// The `mlg_stereo` binary: dispatch, `infer` outputs, and every error path's exit code and message.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../test_support.hpp"
#include "cli_test_support.hpp"

namespace {

namespace fs = std::filesystem;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    // Textured colour pair with a constant 9 px shift.
    cv::Mat texture(96, 140, CV_8UC3);
    cv::randu(texture, cv::Scalar::all(0), cv::Scalar::all(256));
    cv::imwrite(file("left.png"), texture(cv::Rect(0, 0, 128, 96)));
    cv::imwrite(file("right.png"), texture(cv::Rect(9, 0, 128, 96)));
    cv::imwrite(file("small.png"), texture(cv::Rect(0, 0, 64, 48)));
    std::ofstream(file("garbage.png")) << "not an image";
    std::ofstream(file("bad_calib.txt")) << "cam0=[500 0 64; 0 500 48; 0 0 1]\ncam1=[500 0 64; 0 500 48; 0 0 1]\n";
  }
  std::string file(const std::string& name) const { return dir_.file(name); }
  std::string pair() const { return "--left " + file("left.png") + " --right " + file("right.png"); }
  std::string sgbm() const { return "infer --backend sgbm " + pair() + " --max-disp 32 --out " + file("out"); }

  mlg_stereo::test::ScratchDir dir_;
};

void expect_failure(const CliResult& r, int code, const std::string& fragment) {
  EXPECT_EQ(r.code, code) << r.output;
  EXPECT_NE(r.output.find(fragment), std::string::npos) << "expected '" << fragment << "' in:\n" << r.output;
}

long ply_vertex_count(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("element vertex ", 0) == 0) return std::stol(line.substr(15));
  }
  return -1;
}

TEST_F(Cli, InferSgbmWritesAllOutputs) {
  const CliResult r = run_cli(sgbm() + " --fx 500 --baseline 0.1 --cx 64 --cy 48");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("matching 128x96"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("backend sgbm"), std::string::npos) << r.output;
  for (const char* name : {"disparity.pfm", "disparity.png", "disparity_color.png", "depth.pfm", "cloud.ply"}) {
    EXPECT_TRUE(fs::is_regular_file(file("out/") + name)) << name;
    EXPECT_NE(r.output.find(std::string("writing ") + file("out/") + name), std::string::npos) << r.output;
  }
  const cv::Mat png = cv::imread(file("out/disparity.png"), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(png.type(), CV_16UC1);
  EXPECT_EQ(png.size(), cv::Size(128, 96));
  const cv::Mat color = cv::imread(file("out/disparity_color.png"), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(color.type(), CV_8UC3);
  EXPECT_EQ(color.size(), cv::Size(128, 96));
  // PFM header: "Pf\n128 96\n-1.0\n" + 128*96 floats.
  for (const char* name : {"disparity.pfm", "depth.pfm"}) {
    std::ifstream pfm(file("out/") + name, std::ios::binary);
    std::string magic, scale;
    int w = 0, h = 0;
    pfm >> magic >> w >> h >> scale;
    EXPECT_EQ(magic, "Pf");
    EXPECT_EQ(w, 128);
    EXPECT_EQ(h, 96);
    EXPECT_EQ(fs::file_size(file("out/") + name), 15u + 128u * 96u * 4u);
  }
  // Most pixels right of the search range have the 9 px disparity; KITTI PNG value 9 * 256.
  EXPECT_NEAR(png.at<std::uint16_t>(48, 90), 9 * 256, 32);
  const long vertices = ply_vertex_count(file("out/cloud.ply"));
  EXPECT_GT(vertices, 128 * 96 / 2);
  EXPECT_LE(vertices, 128 * 96);
}

TEST_F(Cli, InferWithoutCalibrationWritesDisparityOnly) {
  const CliResult r = run_cli(sgbm());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(file("out/disparity.pfm")));
  EXPECT_FALSE(fs::exists(file("out/depth.pfm")));
  EXPECT_FALSE(fs::exists(file("out/cloud.ply")));
}

TEST_F(Cli, InferWithCalibrationFile) {
  std::ofstream(file("calib.txt")) << "cam0=[500 0 64; 0 500 48; 0 0 1]\ncam1=[500 0 60; 0 500 48; 0 0 1]\n"
                                      "doffs=-4\nbaseline=100\n";
  const CliResult r = run_cli(sgbm() + " --calib " + file("calib.txt"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(file("out/cloud.ply")));
}

TEST_F(Cli, Dispatch) {
  expect_failure(run_cli(""), 2, "usage: mlg_stereo");
  expect_failure(run_cli("frobnicate"), 2, "unknown command 'frobnicate'");
  const CliResult help = run_cli("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.output.find("infer"), std::string::npos) << help.output;
  const CliResult infer_help = run_cli("infer --help");
  EXPECT_EQ(infer_help.code, 0);
  EXPECT_NE(infer_help.output.find("--max-disp"), std::string::npos) << infer_help.output;
}

// --sequence: a folder of frames through one stream. Without --warm-start each frame's output is exactly what
// `infer` gives that pair on its own; with it the frames after the first start warm (the mlg backend).
TEST_F(Cli, InferSequenceMatchesEachFrameAsOneStream) {
  for (const char* frame : {"f0", "f1", "f2"}) {
    fs::create_directories(file("seq/") + frame);
    fs::copy_file(file("left.png"), file("seq/") + frame + "/im0.png");
    fs::copy_file(file("right.png"), file("seq/") + frame + "/im1.png");
  }
  const CliResult single = run_cli(sgbm());
  ASSERT_EQ(single.code, 0) << single.output;
  const CliResult cold = run_cli("infer --backend sgbm --sequence " + file("seq") + " --max-disp 32 --out " + file("seq_out"));
  ASSERT_EQ(cold.code, 0) << cold.output;
  const auto bytes = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string expected = bytes(file("out/disparity.pfm"));
  ASSERT_GT(expected.size(), 128u * 96u * 4u);
  for (const char* frame : {"f0", "f1", "f2"}) {
    EXPECT_EQ(bytes(file("seq_out/") + frame + "/disparity.pfm"), expected) << frame;
    EXPECT_TRUE(fs::is_regular_file(file("seq_out/") + frame + "/disparity_color.png")) << frame;
  }
  EXPECT_NE(cold.output.find("frame f0: cold (warm start off)"), std::string::npos) << cold.output;
  EXPECT_NE(cold.output.find("frame f2: cold (warm start off)"), std::string::npos) << cold.output;
  EXPECT_NE(cold.output.find("done: 3 frames"), std::string::npos) << cold.output;

  const CliResult warm = run_cli("infer --config tiny --sequence " + file("seq") + " --max-disp 32 --iters 2 --warm-start --out " +
                                 file("warm_out"));
  ASSERT_EQ(warm.code, 0) << warm.output;
  EXPECT_NE(warm.output.find("frame f0: cold (first frame)"), std::string::npos) << warm.output;
  EXPECT_NE(warm.output.find("frame f1: warm"), std::string::npos) << warm.output;
  EXPECT_NE(warm.output.find("frame f2: warm"), std::string::npos) << warm.output;
  EXPECT_TRUE(fs::is_regular_file(file("warm_out/f2/disparity.pfm")));

  expect_failure(run_cli("infer --backend sgbm --sequence " + file("seq") + " " + pair() + " --out x"), 2, "--sequence");
  expect_failure(run_cli(sgbm() + " --warm-start"), 2, "--sequence");
  expect_failure(run_cli("infer --backend sgbm --sequence " + file("nothing_here") + " --out x"), 1, "nothing_here");
  expect_failure(run_cli("infer --backend sgbm --sequence " + file("seq") + " --dataset kitti9 --out x"), 1, "--dataset");
}

TEST_F(Cli, UsageErrorsExitTwo) {
  expect_failure(run_cli(sgbm() + " --bogus 3"), 2, "--bogus");
  expect_failure(run_cli("infer --backend sgbm " + pair()), 2, "--out");
  expect_failure(run_cli("infer --backend sgbm --right " + file("right.png") + " --out x"), 2, "--left");
  expect_failure(run_cli(sgbm() + " --iters"), 2, "--iters");
  expect_failure(run_cli(sgbm() + " --out " + file("o2")), 2, "--out");  // given twice
  expect_failure(run_cli(sgbm() + " --fx 500 --baseline 0.1"), 2, "--cx");
  expect_failure(run_cli(sgbm() + " --calib " + file("c.txt") + " --fx 500"), 2, "--calib");
  expect_failure(run_cli("infer --backend torchscript " + pair() + " --out " + file("out")), 2, "--model");
}

TEST_F(Cli, BadValuesExitOne) {
  expect_failure(run_cli(sgbm() + " --iters 0"), 1, "--iters");
  expect_failure(run_cli(sgbm() + " --iters 65"), 1, "--iters");
  expect_failure(run_cli(sgbm() + " --iters many"), 1, "--iters");
  expect_failure(run_cli("infer --backend sgbm " + pair() + " --out x --max-disp 5000"), 1, "--max-disp");
  expect_failure(run_cli("infer --backend sgbm " + pair() + " --out x --max-disp 64px"), 1, "--max-disp");
  expect_failure(run_cli("infer --backend sgbm " + pair() + " --out x --max-disp 0"), 1, "--max-disp");
  expect_failure(run_cli(sgbm() + " --backend bm"), 2, "--backend");  // given twice
  expect_failure(run_cli("infer --backend bm " + pair() + " --out x"), 1, "--backend");
  expect_failure(run_cli(sgbm() + " --device gpu"), 1, "--device");
  expect_failure(run_cli(sgbm() + " --precision int8"), 1, "--precision");
  expect_failure(run_cli(sgbm() + " --fx -5 --baseline 0.1 --cx 64 --cy 48"), 1, "--fx");
  expect_failure(run_cli(sgbm() + " --fx 500 --baseline 0 --cx 64 --cy 48"), 1, "--baseline");
  expect_failure(run_cli(sgbm() + " --scale 0"), 1, "--scale");
  expect_failure(run_cli(sgbm() + " --scale 1.5"), 1, "--scale");
  expect_failure(run_cli(sgbm() + " --scale automatic"), 1, "--scale");
}

TEST_F(Cli, InferAtHalfScaleWritesInputSizeInInputPixels) {
  // The 9 px shift is 4.5 px at half size; the written disparity is back in input pixels.
  const CliResult r = run_cli(sgbm() + " --scale 0.5");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("matched at 64x48 (scale 0.500)"), std::string::npos) << r.output;
  const cv::Mat png = cv::imread(file("out/disparity.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(png.size(), cv::Size(128, 96));
  EXPECT_NEAR(png.at<std::uint16_t>(48, 90), 9 * 256, 256);
}

TEST_F(Cli, FileErrorsNameTheFile) {
  const std::string out = " --out " + file("out");
  expect_failure(run_cli("infer --backend sgbm --left " + file("nope.png") + " --right " + file("right.png") + out), 1,
                 file("nope.png"));
  expect_failure(run_cli("infer --backend sgbm --left " + file("left.png") + " --right " + file("garbage.png") + out),
                 1, file("garbage.png"));
  const CliResult sizes = run_cli("infer --backend sgbm --left " + file("left.png") + " --right " + file("small.png") + out);
  expect_failure(sizes, 1, "differ in size");
  EXPECT_NE(sizes.output.find(file("small.png")), std::string::npos) << sizes.output;
  const CliResult calib = run_cli(sgbm() + " --calib " + file("bad_calib.txt"));
  expect_failure(calib, 1, file("bad_calib.txt"));
  EXPECT_NE(calib.output.find("baseline"), std::string::npos) << calib.output;
  expect_failure(run_cli(sgbm() + " --calib " + file("absent_calib.txt")), 1, file("absent_calib.txt"));
  expect_failure(run_cli("infer --backend torchscript --model " + file("absent.pt") + " " + pair() + out), 1,
                 file("absent.pt"));
  EXPECT_FALSE(fs::exists(file("out/disparity.pfm")));
}

TEST_F(Cli, MlgWithoutModelUsesTheShippedOneOrExplains) {
  const std::string shipped = std::string(MLG_SOURCE_DIR) + "/models/mlg_stereo_default.safetensors";
  const CliResult r = run_cli("infer " + pair() + " --iters 1 --max-disp 32 --threads 2 --out " + file("out"));
  if (fs::exists(shipped)) {
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("mlg_stereo_default.safetensors"), std::string::npos) << r.output;
    EXPECT_TRUE(fs::exists(file("out/disparity.pfm")));
    return;
  }
  expect_failure(r, 1, "no default model");
  EXPECT_NE(r.output.find("--config"), std::string::npos) << r.output;
}

}  // namespace
