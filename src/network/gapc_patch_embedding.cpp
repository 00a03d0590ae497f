#include "mlg_stereo/network/gapc_patch_embedding.hpp"

#include "mlg_stereo/network/ops/patch_embedding_kernel.hpp"
#include "mlg_stereo/network/positional_encoding.hpp"

namespace F = torch::nn::functional;

namespace mlg_stereo {
namespace {

int64_t log2_exact(int64_t value) {
  int64_t n = 0;
  while ((int64_t{1} << n) < value) ++n;
  TORCH_CHECK(value >= 2 && (int64_t{1} << n) == value, "GapcPatchEmbedding: patch stride must be a power of two ",
              ">= 2, got ", value);
  return n;
}

// Each conv halves the length (k6 s2 p2 on an even length); widths double up to embed_dim.
torch::nn::Sequential strided_convs(int64_t in_channels, int64_t embed_dim, int64_t layers) {
  TORCH_CHECK(embed_dim % (int64_t{1} << (layers - 1)) == 0, "GapcPatchEmbedding: embed_dim ", embed_dim,
              " cannot be halved ", layers - 1, " times");
  torch::nn::Sequential seq;
  for (int64_t i = 0; i < layers; ++i) {
    const auto out = embed_dim >> (layers - 1 - i);
    if (i > 0) seq->push_back(torch::nn::ReLU());
    seq->push_back(torch::nn::Conv1d(torch::nn::Conv1dOptions(in_channels, out, 6).stride(2).padding(2)));
    in_channels = out;
  }
  return seq;
}

}  // namespace

GapcPatchEmbeddingImpl::GapcPatchEmbeddingImpl(const ModelConfig& config)
    : patch_stride(config.patch_stride), embed_dim(config.embed_dim) {
  const auto token_dim = 2 * embed_dim;
  proj = register_module("proj", strided_convs(config.groups, embed_dim, log2_exact(patch_stride)));
  ffn_coord = register_module("ffn_coord",
                              torch::nn::Sequential(torch::nn::Conv1d(torch::nn::Conv1dOptions(token_dim, token_dim, 1)),
                                                    torch::nn::ReLU(),
                                                    torch::nn::Conv1d(torch::nn::Conv1dOptions(token_dim, token_dim, 1))));
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({token_dim})));
}

torch::Tensor GapcPatchEmbeddingImpl::forward(const torch::Tensor& sequences) {
  return forward_columns(sequences.permute({1, 2, 0}));
}

// The 1-D convolutions along disparity run as 2-D convolutions of one image whose columns are the pixels
// (kernel 6 x 1, stride 2 x 1), in channels-last memory: oneDNN runs that faster than a batch of 16384 short
// sequences of 8 channels, and the last LayerNorm then reads its channels contiguously (16384 pixels of
// the tiny model: 112 -> 71 ms).
torch::Tensor GapcPatchEmbeddingImpl::forward_columns(const torch::Tensor& columns) {
  if (patch_embedding_kernel_applies(*this, columns)) return fused_patch_embedding(*this, columns);
  const auto n = columns.size(2);
  const auto pad = (patch_stride - columns.size(1) % patch_stride) % patch_stride;
  auto x = columns.unsqueeze(0);  // 1 x G x Z x n
  if (pad > 0) x = F::pad(x, F::PadFuncOptions({0, 0, 0, pad}));
  x = apply_as_columns(proj, x.contiguous(at::MemoryFormat::ChannelsLast), {2, 1}, {2, 0});  // 1 x Ce x T x n
  // Token t covers disparities [s_p t, s_p (t+1)): encode its centre.
  const auto tokens = x.size(2);
  auto centre = torch::arange(tokens, x.options()) * static_cast<double>(patch_stride) + patch_stride / 2.0;
  auto pe = sine_encoding_1d(centre, embed_dim).t().view({1, embed_dim, tokens, 1}).expand({1, embed_dim, tokens, n});
  x = torch::cat({x, pe}, 1).contiguous(at::MemoryFormat::ChannelsLast);
  x = apply_as_columns(ffn_coord, x, {1, 1}, {0, 0});  // 1 x 2Ce x T x n
  return norm->forward(x.permute({0, 3, 2, 1})).squeeze(0);                   // n x T x 2Ce
}

// Runs a Sequential of Conv1d and ReLU along the rows of a 1 x C x Z x n image, each Conv1d as a k x 1 conv2d.
torch::Tensor GapcPatchEmbeddingImpl::apply_as_columns(const torch::nn::Sequential& layers, torch::Tensor x,
                                                       std::vector<int64_t> stride, std::vector<int64_t> padding) {
  for (const auto& layer : layers->children()) {
    if (const auto* conv = layer->as<torch::nn::Conv1dImpl>()) {
      x = torch::conv2d(x, conv->weight.unsqueeze(-1), conv->bias, stride, padding);
    } else {
      TORCH_CHECK(layer->as<torch::nn::ReLUImpl>() != nullptr, "GapcPatchEmbedding: unexpected layer ", layer->name());
      x = torch::relu(x);
    }
  }
  return x;
}

}  // namespace mlg_stereo
