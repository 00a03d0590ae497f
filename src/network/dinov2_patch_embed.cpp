#include "mlg_stereo/network/dinov2_patch_embed.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

Dinov2PatchEmbedImpl::Dinov2PatchEmbedImpl(int64_t patch_size, int64_t dim) {
  proj = register_module("proj", nn::Conv2d(nn::Conv2dOptions(3, dim, patch_size).stride(patch_size)));
}

torch::Tensor Dinov2PatchEmbedImpl::forward(const torch::Tensor& images) {
  return proj->forward(images).flatten(2).transpose(1, 2);  // N x D x h x w -> N x hw x D
}

}  // namespace mlg_stereo
