// Strict state-dict handling for libtorch modules: everything is checked before anything is copied, and a
// mismatch is reported in full (missing keys, unexpected keys, shape mismatches) rather than key by key.
#pragma once

#include <string>

#include "mlg_stereo/weights/tensor_map.hpp"

namespace mlg_stereo {

// Parameters and buffers, recursively, under their dotted names; the module's own tensors (not copies).
TensorMap state_dict(const torch::nn::Module& m);

// Copies every tensor into m (converting dtype/device) under NoGradGuard. Throws std::runtime_error starting
// with source when the key sets or shapes differ; nothing is modified then.
void load_state_dict_strict(torch::nn::Module& m, const TensorMap& tensors, const std::string& source);

// Same, restricted to the module entries under prefix (e.g. "mgfn.backbone"; a trailing '.' is optional).
// The keys of tensors are relative to the prefix (e.g. "blocks.0.attn.qkv.weight"); every module entry
// under the prefix must be provided, and nothing else may be.
void load_state_dict_partial(torch::nn::Module& m, const TensorMap& tensors, const std::string& prefix,
                             const std::string& source);

// The entries of tensors under prefix, with the prefix removed (to load one part of a full model's map).
TensorMap select_prefix(const TensorMap& tensors, const std::string& prefix);

}  // namespace mlg_stereo
