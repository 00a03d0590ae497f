// A pickle virtual machine limited to what torch.save emits for state dicts. It never imports or calls
// anything: the few GLOBALs it knows (collections.OrderedDict, torch._utils._rebuild_tensor_v2 and
// _rebuild_parameter, torch.*Storage, torch dtypes) are interpreted, every other GLOBAL is an error.
// Stack, memo, mark stack and object count are bounded, and every index is checked.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "mlg_stereo/weights/tensor_map.hpp"

namespace mlg_stereo {

// Returns the storage with this key as an owned 1-D CPU tensor of numel elements of dtype; called once per key.
using StorageLoader = std::function<torch::Tensor(const std::string& key, torch::ScalarType dtype, uint64_t numel)>;

struct PickleLimits {
  uint64_t max_stack = uint64_t(1) << 22;
  uint64_t max_objects = uint64_t(1) << 21;
  uint64_t max_memo = uint64_t(1) << 21;
  // Bytes of tensors copied out of storages (views); bounds what a small hostile file can make us allocate.
  uint64_t max_copied_bytes = uint64_t(1) << 30;
};

// Runs the pickle program and returns its tensors. The result must be a dict. When it holds a dict of
// tensors under "model", "state_dict", "teacher" or "student" (first match in that order), that dict is
// returned; otherwise top-level tensors are returned as is and dicts one level down are flattened with '.'.
// Non-tensor values are ignored. Errors are std::runtime_error starting with source.
TensorMap unpickle_tensors(const std::string& program, const StorageLoader& load_storage, const std::string& source,
                           const PickleLimits& limits = {});

}  // namespace mlg_stereo
