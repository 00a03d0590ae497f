// bf16 on the CPU through autocast: convolutions and matrix products run in bf16 through oneDNN (native on
// AVX512-BF16 CPUs), while the operators without bf16 CPU kernels in libtorch 1.13 (replication padding,
// grid sampling) and the numerically delicate ones (softmax, norms, the disparity soft-argmin) stay fp32, and
// so do the weights. CUDA runs bf16 weights directly instead.
#pragma once

#include <string>

#include <torch/torch.h>

namespace mlg_stereo {

// libtorch's bf16 autocast for `device` (kCPU or kCUDA) on or off, on the calling thread; the API moved in
// libtorch 2.4.
void set_bf16_autocast(torch::DeviceType device, bool enabled);

// Whether layer, batch and instance norms with fp32 weights accept the bf16 output of an autocast
// convolution on this libtorch (1.13 through the package's own registrations, 2.x natively): probed once on
// tiny tensors, so that an unknown libtorch falls back to fp32 instead of failing every frame.
bool cpu_autocast_runs_norms();

// What a model's weights and inputs are stored in for `precision` on `device`: fp32 for bf16 on the CPU
// (autocast converts per operator), the precision itself elsewhere.
torch::ScalarType storage_dtype(torch::ScalarType precision, const torch::Device& device);
// Whether `precision` on `device` runs under CpuBf16Autocast.
bool uses_cpu_autocast(torch::ScalarType precision, const torch::Device& device);

// What runs for `precision` on `device`, for reports: "fp32", "bf16 features" (the CPU autocast), "bf16",
// "fp16".
std::string precision_ran(torch::ScalarType precision, const torch::Device& device);

// Scoped: on for the guard's lifetime when `enable`, then off with the cast cache cleared. One thread's
// state: construct it on the thread that runs the forward pass.
class CpuBf16Autocast {
 public:
  explicit CpuBf16Autocast(bool enable);
  ~CpuBf16Autocast();
  CpuBf16Autocast(const CpuBf16Autocast&) = delete;
  CpuBf16Autocast& operator=(const CpuBf16Autocast&) = delete;

 private:
  bool on_;
};

}  // namespace mlg_stereo
