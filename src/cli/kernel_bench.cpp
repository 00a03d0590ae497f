#include "kernel_bench.hpp"

#include <algorithm>
#include <chrono>
#include <functional>
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include "mlg_stereo/common/compute_options.hpp"

namespace mlg_stereo::cli {
namespace {

struct Kernel {
  std::string name;
  double flops;  // per call
  std::function<torch::Tensor(const std::vector<torch::Tensor>&)> call;
  std::vector<std::vector<int64_t>> shapes;  // inputs, NCHW / NCDHW
};

// Shapes of the shipped model at 640x480: the recurrent unit's and heads' 3x3 convolutions at 1/4 scale,
// the ViT's MLP over the tokens of both views, the local cost volume's 3-D convolutions.
std::vector<Kernel> kernels() {
  const auto conv2d = [](const std::vector<torch::Tensor>& t) { return torch::conv2d(t[0], t[1], {}, 1, 1); };
  const auto conv3d = [](const std::vector<torch::Tensor>& t) { return torch::conv3d(t[0], t[1], {}, 1, 1); };
  const auto matmul = [](const std::vector<torch::Tensor>& t) { return torch::matmul(t[0], t[1]); };
  const double hw = 120.0 * 160.0;
  return {
      {"conv2d 3x3 16->16 at 160x120", 2.0 * 16 * 16 * 9 * hw, conv2d, {{1, 16, 120, 160}, {16, 16, 3, 3}}},
      {"conv2d 3x3 64->64 at 160x120", 2.0 * 64 * 64 * 9 * hw, conv2d, {{1, 64, 120, 160}, {64, 64, 3, 3}}},
      {"matmul 4800x64 * 64x256", 2.0 * 4800 * 64 * 256, matmul, {{4800, 64}, {64, 256}}},
      {"conv3d 3x3x3 8->8 at 48x120x160", 2.0 * 8 * 8 * 27 * 48 * hw, conv3d, {{1, 8, 48, 120, 160}, {8, 8, 3, 3, 3}}},
  };
}

double median_ms(const std::function<void()>& f, int64_t runs) {
  f();  // warm-up: oneDNN primitive creation
  std::vector<double> ms;
  for (int64_t i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

torch::Tensor in_order(const torch::Tensor& t, bool channels_last) {
  if (!channels_last) return t;
  if (t.dim() == 4) return t.contiguous(at::MemoryFormat::ChannelsLast);
  if (t.dim() == 5) return t.contiguous(at::MemoryFormat::ChannelsLast3d);
  return t;
}

}  // namespace

JsonValue run_kernel_bench(const torch::Device& device, int64_t runs) {
  torch::InferenceMode guard;
  std::vector<torch::ScalarType> precisions{torch::kFloat32};
  if (device.is_cuda() || cpu_runs_bf16()) precisions.push_back(torch::kBFloat16);
  JsonValue out = JsonValue::array();
  std::cout << "kernels (" << device << ", median of " << runs << "):\n";
  for (const auto& k : kernels()) {
    for (const auto dtype : precisions) {
      for (const bool channels_last : {false, true}) {
        if (channels_last && k.shapes[0].size() < 4) continue;  // a matrix has no channel order
        std::vector<torch::Tensor> inputs;
        for (const auto& shape : k.shapes) inputs.push_back(in_order(torch::randn(shape).to(device, dtype), channels_last));
        const double ms = median_ms([&] {
          k.call(inputs);
          if (device.is_cuda()) torch::cuda::synchronize();
        }, runs);
        const double gflops = k.flops / ms / 1e6;
        const std::string precision = dtype == torch::kFloat32 ? "fp32" : "bf16";
        std::cout << "    " << std::left << std::setw(34) << k.name << std::setw(5) << precision << std::setw(14)
                  << (channels_last ? "channels-last" : "default") << std::right << std::fixed << std::setprecision(2)
                  << std::setw(9) << ms << " ms " << std::setprecision(0) << std::setw(7) << gflops << " GFLOP/s\n";
        JsonValue j = JsonValue::object();
        j["kernel"] = k.name;
        j["precision"] = precision;
        j["channels_last"] = channels_last;
        j["ms"] = ms;
        j["gflops_per_s"] = gflops;
        out.push_back(j);
      }
    }
  }
  return out;
}

}  // namespace mlg_stereo::cli
