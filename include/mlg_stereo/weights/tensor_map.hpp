// Named tensors, the exchange type between weight files, converters and modules.
#pragma once

#include <map>
#include <string>

#include <torch/torch.h>

namespace mlg_stereo {

using TensorMap = std::map<std::string, torch::Tensor>;

}  // namespace mlg_stereo
