#include "mlg_stereo/network/dinov2_block.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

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
