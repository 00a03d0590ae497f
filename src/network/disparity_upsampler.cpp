#include "mlg_stereo/network/disparity_upsampler.hpp"

#include "mlg_stereo/network/context_upsample.hpp"
#include "mlg_stereo/network/ops/doubling_transposed_conv.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

namespace {

// Kernel 4, stride 2, padding 1 doubles the size exactly.
nn::ConvTranspose2d doubling_deconv(int64_t in, int64_t out, bool bias) {
  return nn::ConvTranspose2d(nn::ConvTranspose2dOptions(in, out, 4).stride(2).padding(1).bias(bias));
}

torch::Tensor leaky(const torch::Tensor& x) { return torch::leaky_relu(x, 0.01); }  // nn.LeakyReLU() default

}  // namespace

DisparityUpsamplerImpl::DisparityUpsamplerImpl(int64_t hidden_dim) {
  const int64_t fused = kMaskChannels + kStemChannels;
  mask_conv_ = register_module("mask_conv", nn::Conv2d(nn::Conv2dOptions(hidden_dim, kMaskChannels, 3).padding(1)));
  up_conv_ = register_module("up_conv", doubling_deconv(kMaskChannels, kMaskChannels, false));
  up_norm_ = register_module("up_norm", nn::BatchNorm2d(kMaskChannels));
  fuse_conv_ = register_module("fuse_conv", nn::Conv2d(nn::Conv2dOptions(fused, fused, 3).padding(1).bias(false)));
  fuse_norm_ = register_module("fuse_norm", nn::BatchNorm2d(fused));
  weight_conv_ = register_module("weight_conv", doubling_deconv(fused, kTaps, true));
}

torch::Tensor DisparityUpsamplerImpl::weights(const torch::Tensor& hidden, const torch::Tensor& stem2x) {
  auto mask = 0.25 * torch::relu(mask_conv_(hidden));  // B x 32 x H4 x W4
  auto up = leaky(up_norm_(apply_transposed_conv2d(up_conv_, mask)));  // B x 32 x H/2 x W/2
  TORCH_CHECK(up.sizes() == stem2x.sizes(), "DisparityUpsampler: stem2x ", stem2x.sizes(), " does not match ",
              up.sizes());
  auto fused = leaky(fuse_norm_(fuse_conv_(torch::cat({up, stem2x}, 1))));  // B x 64 x H/2 x W/2
  // fp32 for the softmax also where the convolution ran in bf16 (CPU autocast): weights that sum to 1 exactly.
  return torch::softmax(apply_transposed_conv2d(weight_conv_, fused).to(torch::kFloat32), 1);  // B x 9 x H x W
}

torch::Tensor DisparityUpsamplerImpl::forward(const torch::Tensor& hidden, const torch::Tensor& disparity,
                                              const torch::Tensor& stem2x) {
  return context_upsample(disparity * static_cast<double>(kScale), weights(hidden, stem2x));
}

}  // namespace mlg_stereo
