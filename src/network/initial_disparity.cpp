#include "mlg_stereo/network/initial_disparity.hpp"

#include "mlg_stereo/network/context_upsample.hpp"
#include "mlg_stereo/network/ops/cpu_volume_kernels.hpp"
#include "mlg_stereo/network/ops/doubling_transposed_conv.hpp"

namespace F = torch::nn::functional;

namespace mlg_stereo {
namespace {

torch::nn::Conv2dOptions conv3x3(int64_t in, int64_t out) { return torch::nn::Conv2dOptions(in, out, 3).padding(1).bias(false); }

// ConvTranspose2d k4 s2 p1: exactly doubles H and W.
torch::nn::ConvTranspose2dOptions up2(int64_t in, int64_t out, bool bias) {
  return torch::nn::ConvTranspose2dOptions(in, out, 4).stride(2).padding(1).bias(bias);
}

torch::Tensor in_leaky(const torch::Tensor& x) { return torch::leaky_relu(F::instance_norm(x), 0.01); }

}  // namespace

torch::Tensor soft_argmin(const torch::Tensor& logits) {
  auto prob = torch::softmax(logits, 1);  // B x D x H x W
  auto bins = torch::arange(logits.size(1), logits.options()).view({1, -1, 1, 1});
  return (prob * bins).sum(1, /*keepdim=*/true);
}

InitialDisparityImpl::InitialDisparityImpl(const ModelConfig& config) {
  classifier = register_module(
      "classifier", torch::nn::Conv3d(torch::nn::Conv3dOptions(config.groups, 1, 3).padding(1).bias(false)));
}

torch::Tensor InitialDisparityImpl::forward(const torch::Tensor& gev) {
  return soft_argmin(one_channel_conv3d(gev, classifier->weight).squeeze(1));  // B x D4 x H4 x W4 -> B x 1 x H4 x W4
}

std::pair<torch::Tensor, torch::Tensor> InitialDisparityImpl::forward_with_probability(const torch::Tensor& gev) {
  auto prob = torch::softmax(one_channel_conv3d(gev, classifier->weight).squeeze(1), 1);  // B x D4 x H4 x W4
  auto bins = torch::arange(prob.size(1), prob.options()).view({1, -1, 1, 1});
  return {(prob * bins).sum(1, /*keepdim=*/true), prob};
}

torch::Tensor disparity_confidence(const torch::Tensor& probability, const torch::Tensor& disparity) {
  TORCH_CHECK(probability.dim() == 4 && disparity.dim() == 4 && disparity.size(1) == 1 &&
                  probability.size(0) == disparity.size(0) && probability.size(2) == disparity.size(2) &&
                  probability.size(3) == disparity.size(3),
              "disparity_confidence: probability ", probability.sizes(), " and disparity ", disparity.sizes(),
              " must be B x D x H x W and B x 1 x H x W");
  auto bins = torch::arange(probability.size(1), probability.options()).view({1, -1, 1, 1});
  auto near = ((bins - disparity).abs() <= 1.5).to(probability.scalar_type());
  return (probability * near).sum(1, /*keepdim=*/true).clamp(0.0, 1.0);
}

InitialDisparityUpsamplerImpl::InitialDisparityUpsamplerImpl(const ModelConfig& config) {
  const auto c4 = kSpxQuarterChannels, c2 = kStem2xChannels;
  spx_4 = register_module("spx_4", torch::nn::Sequential({
                                       {"conv1", torch::nn::Conv2d(conv3x3(config.feature_dim, c4))},
                                       {"norm1", torch::nn::InstanceNorm2d(c4)},
                                       {"act1", torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.01))},
                                       {"conv2", torch::nn::Conv2d(conv3x3(c4, c4))},
                                       {"norm2", torch::nn::InstanceNorm2d(c4)},
                                       {"act2", torch::nn::ReLU()},
                                   }));
  spx_2_up = register_module("spx_2_up", torch::nn::ConvTranspose2d(up2(c4, c2, false)));
  spx_2_conv = register_module("spx_2_conv", torch::nn::Conv2d(conv3x3(2 * c2, 2 * c2)));
  spx = register_module("spx", torch::nn::ConvTranspose2d(up2(2 * c2, 9, true)));
}

torch::Tensor InitialDisparityUpsamplerImpl::weights(const torch::Tensor& left_quarter, const torch::Tensor& stem2x) {
  auto x = in_leaky(apply_transposed_conv2d(spx_2_up, spx_4->forward(left_quarter)));  // B x 32 x H2 x W2
  TORCH_CHECK(x.sizes() == stem2x.sizes(), "InitialDisparityUpsampler: stem2x ", stem2x.sizes(),
              " does not match the upsampled features ", x.sizes());
  x = in_leaky(spx_2_conv->forward(torch::cat({x, stem2x}, 1)));  // B x 64 x H2 x W2
  return torch::softmax(apply_transposed_conv2d(spx, x), 1);                        // B x 9 x H x W
}

torch::Tensor InitialDisparityUpsamplerImpl::forward(const torch::Tensor& d0, const torch::Tensor& left_quarter,
                                                     const torch::Tensor& stem2x) {
  return context_upsample(d0 * 4.0, weights(left_quarter, stem2x));
}

}  // namespace mlg_stereo
