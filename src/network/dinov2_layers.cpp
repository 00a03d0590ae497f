#include "mlg_stereo/network/dinov2_layers.hpp"

#include "mlg_stereo/network/attention_ops.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

Dinov2PatchEmbedImpl::Dinov2PatchEmbedImpl(int64_t patch_size, int64_t dim) {
  proj = register_module("proj", nn::Conv2d(nn::Conv2dOptions(3, dim, patch_size).stride(patch_size)));
}

torch::Tensor Dinov2PatchEmbedImpl::forward(const torch::Tensor& images) {
  return proj->forward(images).flatten(2).transpose(1, 2);  // N x D x h x w -> N x hw x D
}

Dinov2AttentionImpl::Dinov2AttentionImpl(int64_t dim, int64_t heads_) : heads(heads_) {
  qkv = register_module("qkv", nn::Linear(dim, 3 * dim));
  proj = register_module("proj", nn::Linear(dim, dim));
}

torch::Tensor Dinov2AttentionImpl::forward(const torch::Tensor& x) {
  const auto n = x.size(0), t = x.size(1), d = x.size(2);
  // N x T x 3D -> 3 x N x heads x T x head_dim
  auto parts = qkv->forward(x).reshape({n, t, 3, heads, d / heads}).permute({2, 0, 3, 1, 4});
  auto out = scaled_dot_product(parts[0], parts[1], parts[2]);  // N x heads x T x head_dim
  return proj->forward(out.transpose(1, 2).reshape({n, t, d}));
}

Dinov2LayerScaleImpl::Dinov2LayerScaleImpl(int64_t dim, double init) {
  gamma = register_parameter("gamma", torch::full({dim}, init));
}

Dinov2MlpImpl::Dinov2MlpImpl(int64_t dim, int64_t hidden) {
  fc1 = register_module("fc1", nn::Linear(dim, hidden));
  fc2 = register_module("fc2", nn::Linear(hidden, dim));
}

torch::Tensor Dinov2MlpImpl::forward(const torch::Tensor& x) {
  return fc2->forward(torch::gelu(fc1->forward(x)));
}

Dinov2SwigluFfnImpl::Dinov2SwigluFfnImpl(int64_t dim, int64_t hidden) {
  w12 = register_module("w12", nn::Linear(dim, 2 * hidden));
  w3 = register_module("w3", nn::Linear(hidden, dim));
}

torch::Tensor Dinov2SwigluFfnImpl::forward(const torch::Tensor& x) {
  auto halves = w12->forward(x).chunk(2, -1);
  return w3->forward(torch::silu(halves[0]) * halves[1]);
}

Dinov2BlockImpl::Dinov2BlockImpl(const VitConfig& c) {
  auto ln = [&] { return nn::LayerNorm(nn::LayerNormOptions({c.dim}).eps(1e-6)); };
  norm1 = register_module("norm1", ln());
  attn = register_module("attn", Dinov2Attention(c.dim, c.heads));
  ls1 = register_module("ls1", Dinov2LayerScale(c.dim));
  norm2 = register_module("norm2", ln());
  if (c.swiglu) {
    swiglu = register_module("mlp", Dinov2SwigluFfn(c.dim, c.ffn_hidden));
  } else {
    mlp = register_module("mlp", Dinov2Mlp(c.dim, c.ffn_hidden));
  }
  ls2 = register_module("ls2", Dinov2LayerScale(c.dim));
}

torch::Tensor Dinov2BlockImpl::forward(const torch::Tensor& x) {
  auto y = x + ls1->forward(attn->forward(norm1->forward(x)));
  auto h = norm2->forward(y);
  return y + ls2->forward(swiglu ? swiglu->forward(h) : mlp->forward(h));
}

}  // namespace mlg_stereo
