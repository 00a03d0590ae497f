// The device and precision names that the command line, the node, the matchers and the trainer accept,
// parsed in one place so that they agree on spelling, checks and messages.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

namespace mlg_stereo {

// "fp32", "fp16", "bf16", in that order.
const std::vector<std::string>& precision_names();
// For messages and help: "fp32, fp16, bf16" and "cpu, cuda, cuda:N".
std::string precision_names_text();
std::string device_names_text();

// Spelling only (cpu, cuda or cuda:N), for argument checks before anything is loaded.
bool is_device_name(const std::string& name);

// cpu | cuda | cuda:N. Throws std::invalid_argument for another spelling, std::runtime_error when CUDA is
// asked for and this libtorch or machine has none, or the index does not exist; messages name the value.
torch::Device parse_device(const std::string& name);

// fp32 | fp16 | bf16 -> dtype. Throws std::invalid_argument naming the value; reduced precision on a CPU
// device is refused (std::invalid_argument): the CPU kernels run fp32.
torch::ScalarType parse_precision(const std::string& name, const torch::Device& device);

}  // namespace mlg_stereo
