#include "mlg_stereo/common/cpu_autocast.hpp"

#include <ATen/autocast_mode.h>
#include <torch/version.h>

#if TORCH_VERSION_MAJOR < 2
#include <torch/library.h>
#endif

namespace mlg_stereo {
namespace {

#if TORCH_VERSION_MAJOR < 2
// libtorch 1.13's CPU autocast leaves the norms out of its fp32 list, and their CPU kernels refuse a bf16
// input with fp32 weights (2.x runs that mix natively): run them in fp32, as autocast does on CUDA.
at::Tensor fp32(const at::Tensor& t) { return t.scalar_type() == at::kBFloat16 ? t.to(at::kFloat) : t; }

at::Tensor layer_norm_fp32(const at::Tensor& input, at::IntArrayRef shape, const c10::optional<at::Tensor>& weight,
                           const c10::optional<at::Tensor>& bias, double eps, bool cudnn) {
  c10::impl::ExcludeDispatchKeyGuard no_autocast(c10::DispatchKey::AutocastCPU);
  return at::layer_norm(fp32(input), shape, weight, bias, eps, cudnn);
}

at::Tensor batch_norm_fp32(const at::Tensor& input, const c10::optional<at::Tensor>& weight,
                           const c10::optional<at::Tensor>& bias, const c10::optional<at::Tensor>& mean,
                           const c10::optional<at::Tensor>& var, bool training, double momentum, double eps,
                           bool cudnn) {
  c10::impl::ExcludeDispatchKeyGuard no_autocast(c10::DispatchKey::AutocastCPU);
  return at::batch_norm(fp32(input), weight, bias, mean, var, training, momentum, eps, cudnn);
}

at::Tensor instance_norm_fp32(const at::Tensor& input, const c10::optional<at::Tensor>& weight,
                              const c10::optional<at::Tensor>& bias, const c10::optional<at::Tensor>& mean,
                              const c10::optional<at::Tensor>& var, bool use_input_stats, double momentum,
                              double eps, bool cudnn) {
  c10::impl::ExcludeDispatchKeyGuard no_autocast(c10::DispatchKey::AutocastCPU);
  return at::instance_norm(fp32(input), weight, bias, mean, var, use_input_stats, momentum, eps, cudnn);
}
#endif


}  // namespace

void set_bf16_autocast(torch::DeviceType device, bool enabled) {
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
  at::autocast::set_autocast_dtype(device, at::kBFloat16);
  at::autocast::set_autocast_enabled(device, enabled);
#else
  if (device == torch::kCUDA) {
    at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
    at::autocast::set_enabled(enabled);
  } else {
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::set_cpu_enabled(enabled);
  }
#endif
}

bool cpu_autocast_runs_norms() {
  try {
    torch::NoGradGuard no_grad;
    const CpuBf16Autocast guard(true);
    const auto x = torch::conv2d(torch::ones({1, 2, 4, 4}), torch::ones({4, 2, 1, 1}));  // bf16 under autocast
    const auto w = torch::ones({4}), b = torch::zeros({4});
    torch::layer_norm(x.permute({0, 2, 3, 1}), {4}, w, b);
    torch::batch_norm(x, w, b, torch::zeros({4}), torch::ones({4}), false, 0.1, 1e-5, false);
    torch::instance_norm(x, w, b, {}, {}, true, 0.1, 1e-5, false);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

bool uses_cpu_autocast(torch::ScalarType precision, const torch::Device& device) {
  return precision == torch::kBFloat16 && device.is_cpu();
}

torch::ScalarType storage_dtype(torch::ScalarType precision, const torch::Device& device) {
  return uses_cpu_autocast(precision, device) ? torch::kFloat32 : precision;
}

std::string precision_ran(torch::ScalarType precision, const torch::Device& device) {
  if (uses_cpu_autocast(precision, device)) return "bf16 features";
  return precision == torch::kBFloat16 ? "bf16" : precision == torch::kFloat16 ? "fp16" : "fp32";
}

CpuBf16Autocast::CpuBf16Autocast(bool enable) : on_(enable) {
  if (on_) set_bf16_autocast(torch::kCPU, true);
}

CpuBf16Autocast::~CpuBf16Autocast() {
  if (!on_) return;
  set_bf16_autocast(torch::kCPU, false);
  at::autocast::clear_cache();
}

}  // namespace mlg_stereo

#if TORCH_VERSION_MAJOR < 2
TORCH_LIBRARY_IMPL(aten, AutocastCPU, m) {
  m.impl("layer_norm", TORCH_FN(mlg_stereo::layer_norm_fp32));
  m.impl("batch_norm", TORCH_FN(mlg_stereo::batch_norm_fp32));
  m.impl("instance_norm", TORCH_FN(mlg_stereo::instance_norm_fp32));
}
#endif
