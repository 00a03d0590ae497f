#include "mlg_stereo/network/quarter_stem.hpp"

#include "mlg_stereo/network/ops/instance_norm.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {
namespace {

nn::Conv2d conv3x3(int64_t in, int64_t out, int64_t stride = 1) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, 3).stride(stride).padding(1).bias(false));
}

}  // namespace

QuarterStemImpl::QuarterStemImpl(int64_t channels, int64_t feature_dim) {
  // stem_4: BasicConv_IN(32 -> C, stride 2) then conv3x3 + IN + ReLU.
  conv1 = register_module("conv1", conv3x3(32, channels, 2));
  norm1 = register_module("norm1", nn::InstanceNorm2d(channels));
  conv2 = register_module("conv2", conv3x3(channels, channels));
  norm2 = register_module("norm2", nn::InstanceNorm2d(channels));
  // IGEV's conv (BasicConv_IN over the concatenation) and desc (1x1).
  fuse = register_module("fuse", conv3x3(feature_dim + channels, feature_dim));
  fuse_norm = register_module("fuse_norm", nn::InstanceNorm2d(feature_dim));
  desc = register_module("desc", nn::Conv2d(nn::Conv2dOptions(feature_dim, feature_dim, 1)));
}

torch::Tensor QuarterStemImpl::forward(const torch::Tensor& feature, const torch::Tensor& stem2x) {
  auto s = torch::leaky_relu(instance_norm_2d(norm1, conv1->forward(stem2x)), 0.01);
  s = torch::relu(instance_norm_2d(norm2, conv2->forward(s)));  // B x C x H/4 x W/4
  auto x = torch::leaky_relu(instance_norm_2d(fuse_norm, fuse->forward(torch::cat({feature, s}, 1))), 0.01);
  return desc->forward(x);
}

}  // namespace mlg_stereo
