// The device and precision names that the command line, the node, the matchers and the trainer accept,
// parsed in one place so that they agree on spelling, checks and messages.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

namespace mlg_stereo {

// "auto", "fp32", "fp16", "bf16", in that order.
const std::vector<std::string>& precision_names();
// For messages and help: "auto, fp32, fp16, bf16" and "cpu, cuda, cuda:N".
std::string precision_names_text();
std::string device_names_text();

// Spelling only (cpu, cuda or cuda:N), for argument checks before anything is loaded.
bool is_device_name(const std::string& name);

// cpu | cuda | cuda:N. Throws std::invalid_argument for another spelling, std::runtime_error when CUDA is
// asked for and this libtorch or machine has none, or the index does not exist; messages name the value.
torch::Device parse_device(const std::string& name);

// The CPU has AVX512-BF16 (read from CPUID at run time), where oneDNN runs bf16 convolutions and matrix
// products natively; elsewhere bf16 is emulated and slower than fp32.
bool cpu_has_avx512_bf16();
// bf16 on the CPU pays and works: AVX512-BF16, a libtorch built with oneDNN, and its CPU autocast runs the
// norms on bf16 input (cpu_autocast.hpp; checked once, on tiny tensors).
bool cpu_runs_bf16();

// auto | fp32 | fp16 | bf16 -> dtype. auto: bf16 on a CPU where cpu_runs_bf16(), fp32 elsewhere (on CUDA
// too: reduced precision there is the user's choice). Throws std::invalid_argument naming the value; fp16 on
// a CPU device is refused, and bf16 where cpu_runs_bf16() is false: those CPUs run fp32.
torch::ScalarType parse_precision(const std::string& name, const torch::Device& device);

}  // namespace mlg_stereo
