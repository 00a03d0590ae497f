// 1-D patch embedding of one pixel's GAPC row (architecture.md 3.4, after FlowFormer's PatchEmbed): strided
// convs along disparity, a sine encoding of each token's disparity concatenated, FFN_coord and LayerNorm.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class GapcPatchEmbeddingImpl : public torch::nn::Module {
 public:
  explicit GapcPatchEmbeddingImpl(const ModelConfig& config);  // s_p = config.patch_stride
  // sequences: N x G x Z (Z disparities; zero-padded to a multiple of s_p) -> tokens N x T x 2Ce, T = Z / s_p.
  torch::Tensor forward(const torch::Tensor& sequences);
  // The same for columns: G x Z x N (the GAPC's own layout, pixels last) -> tokens N x T x 2Ce.
  torch::Tensor forward_columns(const torch::Tensor& columns);

  torch::nn::Sequential proj{nullptr};       // Conv1d k6 s2 p2, widths G -> .. -> Ce/2 -> Ce, ReLU between
  torch::nn::Sequential ffn_coord{nullptr};  // 1x1 2Ce -> 2Ce, ReLU, 1x1 2Ce -> 2Ce
  torch::nn::LayerNorm norm{nullptr};        // 2Ce
  int64_t patch_stride, embed_dim;

 private:
  static torch::Tensor apply_as_columns(const torch::nn::Sequential& layers, torch::Tensor x,
                                        std::vector<int64_t> stride, std::vector<int64_t> padding);
};
TORCH_MODULE(GapcPatchEmbedding);

}  // namespace mlg_stereo
