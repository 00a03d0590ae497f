// Reads the tensors of a torch.save file (zip format, PyTorch >= 1.6) without Python and without
// torch::pickle_load, which returns None for the OrderedDicts that state_dict() and Meta's DINOv2 .pth
// files hold. Our own zip reader and restricted pickle machine execute nothing.
#pragma once

#include <string>

#include "mlg_stereo/weights/tensor_map.hpp"

namespace mlg_stereo {

// Returns owned CPU tensors (whatever device they were saved from). A dict of tensors under "model",
// "state_dict", "teacher" or "student" is unwrapped; otherwise one level of nested dicts is flattened with
// '.'. Non-tensor values are ignored. Hostile or corrupt files raise std::runtime_error starting with path.
TensorMap load_torch_checkpoint(const std::string& path);

}  // namespace mlg_stereo
