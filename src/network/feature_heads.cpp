#include "mlg_stereo/network/feature_heads.hpp"

#include "mlg_stereo/network/ops/instance_norm.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {
namespace {

nn::Conv2d conv3x3(int64_t in, int64_t out, bool bias, int64_t stride = 1) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, 3).stride(stride).padding(1).bias(bias));
}

torch::Tensor leaky(const torch::Tensor& x) { return torch::leaky_relu(x, 0.01); }

}  // namespace

ImageHeadImpl::ImageHeadImpl(int64_t in, int64_t out) {
  conv = register_module("conv", conv3x3(in, out, false));
  norm = register_module("norm", nn::InstanceNorm2d(nn::InstanceNorm2dOptions(out).affine(true)));
  desc = register_module("desc", nn::Conv2d(nn::Conv2dOptions(out, out, 1)));
}

torch::Tensor ImageHeadImpl::forward(const torch::Tensor& x) {
  return desc->forward(leaky(instance_norm_2d(norm, conv->forward(x))));
}

ContextHeadImpl::ContextHeadImpl(int64_t in, int64_t hidden) {
  conv1 = register_module("conv1", conv3x3(in, in, true));
  norm1 = register_module("norm1", nn::BatchNorm2d(in));
  conv2 = register_module("conv2", conv3x3(in, in, true));
  norm2 = register_module("norm2", nn::BatchNorm2d(in));
  out = register_module("out", conv3x3(in, 2 * hidden, true));
}

torch::Tensor ContextHeadImpl::forward(const torch::Tensor& x) {
  auto y = torch::relu(norm1->forward(conv1->forward(x)));
  y = norm2->forward(conv2->forward(y));
  return out->forward(torch::relu(x + y));
}

StemImpl::StemImpl() {
  conv1 = register_module("conv1", conv3x3(3, 32, false, 2));
  norm1 = register_module("norm1", nn::InstanceNorm2d(32));
  conv2 = register_module("conv2", conv3x3(32, 32, false));
  norm2 = register_module("norm2", nn::InstanceNorm2d(32));
}

torch::Tensor StemImpl::forward(const torch::Tensor& x) {
  auto y = leaky(instance_norm_2d(norm1, conv1->forward(x)));
  return torch::relu(instance_norm_2d(norm2, conv2->forward(y)));
}

}  // namespace mlg_stereo
