// The GAPC patch embedding (network/gapc_patch_embedding.hpp) for CPU inference as one pass per 16 pixels:
// its strided 1-D convolutions, the tokens' sine encoding, FFN_coord and the LayerNorm, with the pixels as
// the vector lanes. The GAPC keeps its pixels contiguous, every layer is a few channels wide (8 -> 2 -> 4 ->
// 8 -> 16 in tiny_live), so libtorch's convolutions and their layout changes (a channels-last copy of the
// whole GAPC) ran at about 20 GFLOP/s: 4.8-6.6 ms of the global cost volume at the live settings' 320x240,
// 4.0-4.1 ms this way; at the full-scale 640x480 frame the copy was 120-200 MB of the peak memory.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

class GapcPatchEmbeddingImpl;

// Whether the kernel can run columns (G x Z x N, float32, CPU, pixels with stride 1, no gradient wanted).
bool patch_embedding_kernel_applies(const GapcPatchEmbeddingImpl& embedding, const torch::Tensor& columns);

// embedding.forward_columns(columns): N x T x 2Ce, float32. Throws where the kernel does not apply.
torch::Tensor fused_patch_embedding(const GapcPatchEmbeddingImpl& embedding, const torch::Tensor& columns);

}  // namespace mlg_stereo
