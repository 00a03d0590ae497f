// DINOv2 backbone weights in one internal naming, the official (facebookresearch/dinov2) one; see
// design/architecture.md section 10. Hugging Face checkpoints are renamed and their q/k/v fused.
#pragma once

#include <cstdint>
#include <string>

#include "mlg_stereo/weights/tensor_map.hpp"

namespace mlg_stereo {

// Accepts the official layout (blocks.N.* or blocks.CHUNK.N.* from block_chunks > 0; any key prefix such
// as "backbone." or "module.") or the Hugging Face layout (embeddings.*, encoder.layer.N.*, optional
// "dinov2." prefix). Keys outside the backbone's prefix are ignored. Returns official names, validated with
// inspect_dinov2; errors start with source_name and name the key, expected and found shapes.
TensorMap dinov2_to_official(const TensorMap& source, const std::string& source_name);

// A torch.save zip ("PK" magic) or a safetensors file, converted with dinov2_to_official.
TensorMap load_dinov2_checkpoint(const std::string& path);

struct Dinov2Info {
  int64_t dim = 0;            // D
  int64_t depth = 0;          // number of blocks
  int64_t heads_hint = 0;     // D / 64 (DINOv2 heads are 64 wide), at least 1
  int64_t num_registers = 0;  // register tokens (0 without registers)
  bool swiglu = false;        // the giant model's SwiGLU MLP (w12/w3) instead of fc1/fc2
  int64_t pos_grid = 0;       // side of the square position-embedding grid (37 for the released models)
};

// Validates official-layout weights against the shape table (listing every problem) and describes them.
Dinov2Info inspect_dinov2(const TensorMap& official, const std::string& source_name = "DINOv2 weights");

}  // namespace mlg_stereo
