// The small rules every tool shares (common/): list splitting, device and precision names.
#include <fstream>
#include <string>
#include <thread>

#include <ATen/Parallel.h>

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <torch/version.h>

#include "../test_support.hpp"
#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/cpu_autocast.hpp"
#include "mlg_stereo/common/cpu_threads.hpp"
#include "mlg_stereo/common/split_list.hpp"

namespace mlg_stereo {
namespace {

using Strings = std::vector<std::string>;

TEST(SplitList, DropsEmptyItems) {
  EXPECT_EQ(split_list("a,b", ','), (Strings{"a", "b"}));
  EXPECT_EQ(split_list(",a,,b,", ','), (Strings{"a", "b"}));
  EXPECT_EQ(split_list("", ','), Strings{});
  EXPECT_EQ(split_list("/x/models:/y", ':'), (Strings{"/x/models", "/y"}));
  EXPECT_EQ(split_list("one", ':'), Strings{"one"});
}

// Our kernels split their rows with at::parallel_for, a header template that runs everything on the calling
// thread unless our own code is compiled with OpenMP (as libtorch's ATen): a build that drops the flag passes
// every accuracy test and halves the kernels' speed on two cores.
TEST(CpuThreads, OurKernelsRunOnLibtorchsThreadCount) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one core: nothing to split";
  const int before = at::get_num_threads();
  set_cpu_threads(2);
  EXPECT_EQ(at::get_num_threads(), 2);
  EXPECT_EQ(kernel_threads(64), 2) << "at::parallel_for in our code ran on one thread: built without OpenMP?";
  EXPECT_EQ(kernel_threads(1), 1);  // one item is never split
  set_cpu_threads(1);
  EXPECT_EQ(kernel_threads(64), 1);
  set_cpu_threads(before);
}

TEST(ComputeOptions, DeviceNames) {
  for (const char* ok : {"cpu", "cuda", "cuda:0", "cuda:12"}) EXPECT_TRUE(is_device_name(ok)) << ok;
  for (const char* bad : {"", "CPU", "gpu", "cuda:", "cuda:x", "cuda:1x", "cpu:0"}) EXPECT_FALSE(is_device_name(bad)) << bad;
  EXPECT_EQ(parse_device("cpu"), torch::Device(torch::kCPU));
  EXPECT_NE(test::error_of([] { parse_device("gpu"); }).find("'gpu'"), std::string::npos);
  EXPECT_THROW(parse_device("gpu"), std::invalid_argument);
  if (!torch::cuda::is_available()) {
    EXPECT_NE(test::error_of([] { parse_device("cuda:0"); }).find("no CUDA"), std::string::npos);
  }
}

TEST(ComputeOptions, Precisions) {
  EXPECT_EQ(precision_names(), (Strings{"auto", "fp32", "fp16", "bf16"}));
  EXPECT_EQ(parse_precision("fp32", torch::kCPU), torch::kFloat32);
  EXPECT_THROW(parse_precision("fp16", torch::kCPU), std::invalid_argument);  // the CPU kernels run fp32
  // auto and bf16 on the CPU follow what the CPU has; CUDA's auto stays fp32.
  const auto cpu_bf16 = cpu_runs_bf16() ? torch::kBFloat16 : torch::kFloat32;
  EXPECT_EQ(parse_precision("auto", torch::kCPU), cpu_bf16);
  if (cpu_runs_bf16()) {
    EXPECT_EQ(parse_precision("bf16", torch::kCPU), torch::kBFloat16);
  } else {
    test::expect_error([] { parse_precision("bf16", torch::kCPU); }, "precision 'bf16'", {"AVX512-BF16"});
  }
  EXPECT_NE(test::error_of([] { parse_precision("half", torch::kCPU); }).find("'half'"), std::string::npos);
  if (torch::cuda::is_available()) {
    EXPECT_EQ(parse_precision("bf16", torch::Device("cuda")), torch::kBFloat16);
    EXPECT_EQ(parse_precision("fp16", torch::Device("cuda")), torch::kFloat16);
    EXPECT_EQ(parse_precision("auto", torch::Device("cuda")), torch::kFloat32);
  }
}

// The CPUID bit against the kernel's own reading of it.
TEST(ComputeOptions, Avx512Bf16DetectionAgreesWithProcCpuinfo) {
  std::ifstream cpuinfo("/proc/cpuinfo");
  if (!cpuinfo) GTEST_SKIP() << "/proc/cpuinfo is absent (not Linux)";
  std::string line, flags;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("flags", 0) == 0) {
      flags = line + " ";
      break;
    }
  }
  if (flags.empty()) GTEST_SKIP() << "/proc/cpuinfo has no flags line (not x86)";
  EXPECT_EQ(cpu_has_avx512_bf16(), flags.find(" avx512_bf16 ") != std::string::npos) << flags;
  EXPECT_EQ(cpu_runs_bf16(), cpu_has_avx512_bf16() && at::hasMKLDNN() && cpu_autocast_runs_norms());
}

// libtorch 1.13's CPU autocast hands the norms a bf16 input with fp32 weights, which its kernels refuse: the
// package's fp32 norm kernels for the autocast key (common/cpu_autocast.cpp) are what make the probe pass.
TEST(ComputeOptions, CpuAutocastRunsTheNorms) {
#if TORCH_VERSION_MAJOR < 2
  if (!at::hasMKLDNN()) GTEST_SKIP() << "libtorch without oneDNN: no bf16 on the CPU";
  EXPECT_TRUE(cpu_autocast_runs_norms());
  const CpuBf16Autocast guard(true);
  const auto x = torch::conv2d(torch::randn({1, 3, 5, 5}), torch::randn({4, 3, 1, 1}));
  EXPECT_EQ(x.scalar_type(), torch::kBFloat16) << "autocast runs the convolution in bf16";
  const auto y = torch::layer_norm(x.permute({0, 2, 3, 1}), {4}, torch::ones({4}), torch::zeros({4}));
  EXPECT_EQ(y.scalar_type(), torch::kFloat32) << "and the norm in fp32";
#else
  GTEST_SKIP() << "libtorch " << TORCH_VERSION << " runs mixed-precision norms itself; probe: "
               << (cpu_autocast_runs_norms() ? "works" : "fails (precision auto runs fp32)");
#endif
}

}  // namespace
}  // namespace mlg_stereo
