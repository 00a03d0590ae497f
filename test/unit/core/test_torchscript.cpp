// TorchScript backend with modules scripted at test time by Debian's python3-torch.
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <unistd.h>

#include <gtest/gtest.h>

#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/matchers/torchscript_matcher.hpp"
#include "synthetic_pairs.hpp"

namespace mlg_stereo {
namespace {

const char* kScript = R"(
import sys
import torch

class Red(torch.nn.Module):  # left red channel, 1x1xHxW
    def forward(self, left: torch.Tensor, right: torch.Tensor) -> torch.Tensor:
        return left[:, 0:1]

class MeanDiff(torch.nn.Module):  # channel mean of left - right, 1xHxW
    def forward(self, left: torch.Tensor, right: torch.Tensor) -> torch.Tensor:
        return (left - right).mean(1)

class Plain(torch.nn.Module):  # HxW
    def forward(self, left: torch.Tensor, right: torch.Tensor) -> torch.Tensor:
        return left[0, 2] + 1.0

class Wrong(torch.nn.Module):  # 1x3xHxW: not a disparity
    def forward(self, left: torch.Tensor, right: torch.Tensor) -> torch.Tensor:
        return left

class Pair(torch.nn.Module):  # a tuple
    def forward(self, left: torch.Tensor, right: torch.Tensor):
        return left[:, 0:1], right

out = sys.argv[1]
for name, module in [("red", Red()), ("meandiff", MeanDiff()), ("plain", Plain()), ("wrong", Wrong()),
                     ("pair", Pair())]:
    torch.jit.script(module).save(out + "/" + name + ".pt")
torch.jit.trace(Red(), (torch.zeros(1, 3, 4, 5), torch.zeros(1, 3, 4, 5))).save(out + "/red_traced.pt")
)";

std::string python() {
  const char* env = std::getenv("MLG_PYTHON");
  return env ? env : "/usr/bin/python3";
}

// Python starts slowly (seconds when the machine is busy): the modules are scripted once per suite.
class TorchScript : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = std::filesystem::temp_directory_path() / ("mlg_stereo_ts_" + std::to_string(::getpid()));
    std::filesystem::create_directories(folder_);
    test::write_file(file("make.py"), kScript);
    const std::string cmd = python() + " " + file("make.py") + " " + folder_.string() + " > " + file("log.txt") +
                            " 2>&1";
    const int rc = std::system(cmd.c_str());
    log_ = test::read_file(file("log.txt"));
    have_torch_ = rc == 0;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    std::filesystem::remove_all(folder_, ec);
  }
  static std::string file(const std::string& name) { return (folder_ / name).string(); }

  void SetUp() override {
    const bool no_python = !std::filesystem::exists(python());
    if (!have_torch_ && (no_python || log_.find("No module named 'torch'") != std::string::npos)) {
      GTEST_SKIP() << "python torch unavailable (" << python() << ": " << log_ << "); install python3-torch";
    }
    ASSERT_TRUE(have_torch_) << "scripting the test modules failed:\n" << log_;
    test::make_shifted_pair(37, 23, 3, CV_8UC3, left_, right_);
  }

  std::unique_ptr<StereoMatcher> make(const std::string& name, const std::string& precision = "fp32") {
    MatcherSpec spec;
    spec.backend = "torchscript";
    spec.model = file(name + ".pt");
    spec.precision = precision;
    return create_matcher(spec);
  }

  static std::filesystem::path folder_;
  static std::string log_;
  static bool have_torch_;
  cv::Mat left_, right_;
};

std::filesystem::path TorchScript::folder_;
std::string TorchScript::log_;
bool TorchScript::have_torch_ = false;

TEST_F(TorchScript, InputIsRgbZeroTo255) {
  for (const char* name : {"red", "red_traced"}) {
    const MatchResult r = make(name)->match(left_, right_, MatchOptions{});
    ASSERT_EQ(r.disparity.type(), CV_32FC1);
    ASSERT_EQ(r.disparity.size(), left_.size());
    cv::Mat red;
    cv::extractChannel(left_, red, 2);  // BGR: red is channel 2
    red.convertTo(red, CV_32F);
    EXPECT_EQ(cv::norm(r.disparity, red, cv::NORM_INF), 0.0) << name;
  }
}

TEST_F(TorchScript, AcceptsOneByHByWAndHByW) {
  const MatchResult diff = make("meandiff")->match(left_, right_, MatchOptions{});
  cv::Mat l, r;
  left_.convertTo(l, CV_32FC3);
  right_.convertTo(r, CV_32FC3);
  const cv::Mat d = l - r;
  const cv::Vec3f px = d.at<cv::Vec3f>(5, 7);
  EXPECT_NEAR(diff.disparity.at<float>(5, 7), (px[0] + px[1] + px[2]) / 3, 1e-4);
  const MatchResult plain = make("plain")->match(left_, right_, MatchOptions{});
  EXPECT_EQ(plain.disparity.at<float>(3, 4), left_.at<cv::Vec3b>(3, 4)[0] + 1.f);  // blue + 1
}

TEST_F(TorchScript, GreyInputIsReplicated) {
  const cv::Mat grey = to_grey8(left_);
  const MatchResult r = make("red")->match(grey, to_grey8(right_), MatchOptions{});
  EXPECT_EQ(r.disparity.at<float>(2, 2), grey.at<uchar>(2, 2));
}

TEST_F(TorchScript, Bfloat16PrecisionNeedsCuda) {
  // A whole TorchScript network runs fp32 on the CPU: bf16 there is refused, auto runs fp32.
  test::expect_error([&] { make("red", "bf16"); }, "torchscript: precision 'bf16'", {"needs a CUDA device"});
  EXPECT_EQ(make("red", "auto")->match(left_, right_, MatchOptions{}).disparity.type(), CV_32FC1);
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device: the bf16 run itself needs one";
  MatcherSpec spec;
  spec.backend = "torchscript";
  spec.model = file("red.pt");
  spec.device = "cuda";
  spec.precision = "bf16";
  // 0..255 integers are exact in bfloat16 (8 significant bits).
  const MatchResult r = create_matcher(spec)->match(left_, right_, MatchOptions{});
  EXPECT_EQ(r.disparity.at<float>(4, 4), left_.at<cv::Vec3b>(4, 4)[2]);
}

TEST_F(TorchScript, WrongOutputsAreErrors) {
  try {
    make("wrong")->match(left_, right_, MatchOptions{});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("shape"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("wrong.pt"), std::string::npos) << e.what();
  }
  EXPECT_THROW(make("pair")->match(left_, right_, MatchOptions{}), std::runtime_error);
}

TEST_F(TorchScript, MissingOrBrokenFileNamesIt) {
  test::write_file(file("broken.pt"), "not a zip archive");
  for (const char* name : {"absent", "broken"}) {
    try {
      make(name);
      FAIL() << name;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(file(std::string(name) + ".pt")), std::string::npos) << e.what();
    }
  }
}

TEST_F(TorchScript, BadDeviceAndPrecision) {
  MatcherSpec spec;
  spec.backend = "torchscript";
  spec.model = file("red.pt");
  spec.precision = "int8";
  test::expect_error([&] { create_matcher(spec); }, "precision 'int8'", {"fp32, fp16 or bf16"});
  spec.precision = "fp32";
  spec.device = "tpu";
  test::expect_error([&] { create_matcher(spec); }, "device 'tpu'", {"cpu, cuda or cuda:N"});
}

}  // namespace
}  // namespace mlg_stereo
