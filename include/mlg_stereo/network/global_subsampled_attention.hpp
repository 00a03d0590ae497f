// Twins GSA with left-image context (architecture.md 3.4 (b), FlowFormer's GlobalSubSampleAttnRPEContext):
// every pixel attends to an sr x sr sub-sampled grid. Keys come from [x ; context] and values from x through
// their own strided sr x sr convs and one shared LayerNorm; sine encodings use 1/4-scale pixel coordinates.
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/constant_cache.hpp"
#include "mlg_stereo/network/feed_forward.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

class GlobalSubsampledAttentionImpl : public torch::nn::Module {
 public:
  explicit GlobalSubsampledAttentionImpl(const ModelConfig& config);
  // x: B x L x H x W x C (H, W multiples of sr); feature: f_{l,1} as B x H x W x dim. Returns x's shape.
  // x += attend(LN1(x), feature); x += MLP(LN2(x)).
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& feature);
  // The attention branch alone (after proj), on already normalised x.
  torch::Tensor attend(const torch::Tensor& x, const torch::Tensor& feature);

  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Linear context_proj{nullptr};  // dim -> Cctx, this layer's own
  torch::nn::Linear q{nullptr};             // C + Cctx -> C
  torch::nn::Conv2d sr_key{nullptr};        // C + Cctx -> C, sr x sr, stride sr
  torch::nn::Conv2d sr_value{nullptr};      // C -> C, sr x sr, stride sr
  torch::nn::LayerNorm norm{nullptr};       // shared by the sub-sampled keys and values
  torch::nn::Linear k{nullptr}, v{nullptr}, proj{nullptr};
  FeedForward mlp{nullptr};  // C -> ratio*C -> C
  int64_t heads, ratio;
  // Query rows per attention call are capped so that one call's logits stay below this many elements.
  int64_t max_logit_elements = int64_t{1} << 26;

 private:
  torch::Tensor subsample(torch::nn::Conv2d conv, const torch::Tensor& x);
  torch::Tensor attention_in_chunks(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);
  // (rows*cols) x n sine encoding of the pixel (column * step, row * step), made once per size.
  torch::Tensor grid_encoding(int64_t rows, int64_t cols, int64_t step, int64_t n, const torch::TensorOptions& options);
  ConstantCache grids_;
};
TORCH_MODULE(GlobalSubsampledAttention);

}  // namespace mlg_stereo
