// Reader and writer for the safetensors format: an 8-byte little-endian header length, a JSON header
// {"name": {"dtype", "shape", "data_offsets"}, "__metadata__": {string: string}} padded with spaces to a
// multiple of 8 bytes, then the raw little-endian tensor bytes.
//
// Loading treats the file as hostile: every size is checked against the file size before anything is
// allocated, and every problem is a std::runtime_error whose message starts with the path.
#pragma once

#include <map>
#include <string>

#include "mlg_stereo/weights/tensor_map.hpp"

namespace mlg_stereo {

// Supported dtypes: F64 F32 F16 BF16 I64 I32 I16 I8 U8 BOOL. Tensors may live on any device and have any
// layout; contiguous CPU copies are written. The file is written next to path and renamed into place.
void save_safetensors(const std::string& path, const TensorMap& tensors,
                      const std::map<std::string, std::string>& metadata = {});

struct SafetensorsFile {
  TensorMap tensors;                            // owned, contiguous CPU tensors
  std::map<std::string, std::string> metadata;  // the __metadata__ map (empty when absent)
};

SafetensorsFile load_safetensors(const std::string& path);

// Upper bound on the JSON header; real headers are kilobytes.
constexpr uint64_t kSafetensorsMaxHeaderBytes = uint64_t(100) << 20;

}  // namespace mlg_stereo
