#include "mlg_stereo/common/compute_options.hpp"

#include "mlg_stereo/common/cpu_autocast.hpp"

#include <stdexcept>

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

namespace mlg_stereo {

const std::vector<std::string>& precision_names() {
  static const std::vector<std::string> names{"auto", "fp32", "fp16", "bf16"};
  return names;
}

std::string precision_names_text() {
  std::string text;
  for (const auto& name : precision_names()) text += (text.empty() ? "" : ", ") + name;
  return text;
}

std::string device_names_text() { return "cpu, cuda, cuda:N"; }

bool is_device_name(const std::string& name) {
  return name == "cpu" || name == "cuda" ||
         (name.rfind("cuda:", 0) == 0 && name.size() > 5 && name.find_first_not_of("0123456789", 5) == std::string::npos);
}

torch::Device parse_device(const std::string& name) {
  if (!is_device_name(name)) throw std::invalid_argument("device '" + name + "': expected cpu, cuda or cuda:N");
  if (name == "cpu") return torch::kCPU;
  if (!torch::cuda::is_available()) {
    throw std::runtime_error("device '" + name + "': this libtorch has no CUDA support or no GPU is visible");
  }
  const torch::Device device(name);
  if (device.has_index() && device.index() >= static_cast<int>(torch::cuda::device_count())) {
    throw std::runtime_error("device '" + name + "': only " + std::to_string(torch::cuda::device_count()) +
                             " CUDA device(s) visible");
  }
  return device;
}

bool cpu_has_avx512_bf16() {
#if defined(__x86_64__) || defined(__i386__)
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
  if (!__get_cpuid_count(7, 1, &eax, &ebx, &ecx, &edx)) return false;
  return (eax >> 5) & 1u;  // CPUID.(EAX=7, ECX=1):EAX bit 5 = AVX512_BF16
#else
  return false;
#endif
}

bool cpu_runs_bf16() {
  static const bool runs = cpu_has_avx512_bf16() && at::hasMKLDNN() && cpu_autocast_runs_norms();
  return runs;
}

torch::ScalarType parse_precision(const std::string& name, const torch::Device& device) {
  if (name == "fp32") return torch::kFloat32;
  if (name == "auto") return device.is_cpu() && cpu_runs_bf16() ? torch::kBFloat16 : torch::kFloat32;
  if (name != "fp16" && name != "bf16") {
    throw std::invalid_argument("precision '" + name + "': expected auto, fp32, fp16 or bf16");
  }
  if (!device.is_cuda()) {
    if (name == "bf16" && cpu_runs_bf16()) return torch::kBFloat16;
    throw std::invalid_argument("precision '" + name + "' needs a CUDA device" +
                                (name == "bf16" ? std::string(" or a CPU with AVX512-BF16 and a libtorch with oneDNN") : "") +
                                "; use fp32 on this CPU");
  }
  return name == "fp16" ? torch::kFloat16 : torch::kBFloat16;
}

}  // namespace mlg_stereo
