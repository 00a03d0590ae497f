#include "mlg_stereo/network/gapc_patch_embedding.hpp"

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
  const auto n = sequences.size(0);
  const auto pad = (patch_stride - sequences.size(2) % patch_stride) % patch_stride;
  auto x = proj->forward(pad > 0 ? F::pad(sequences, F::PadFuncOptions({0, pad})) : sequences);  // N x Ce x T
  // Token t covers disparities [s_p t, s_p (t+1)): encode its centre.
  auto centre = torch::arange(x.size(2), x.options()) * static_cast<double>(patch_stride) + patch_stride / 2.0;
  auto pe = sine_encoding_1d(centre, embed_dim).t().unsqueeze(0).expand({n, embed_dim, x.size(2)});
  x = ffn_coord->forward(torch::cat({x, pe}, 1));  // N x 2Ce x T
  return norm->forward(x.transpose(1, 2));          // N x T x 2Ce
}

}  // namespace mlg_stereo
