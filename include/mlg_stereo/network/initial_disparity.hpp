// Initial disparity from the GEV (architecture.md 4): a 3-D classifier, softmax over disparity and
// soft-argmin; and IGEV's spatial upsampler (spx_4, spx_2, spx) that lifts it to full resolution for L_init.
#pragma once

#include <torch/torch.h>

#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {

// Widths of IGEV's upsampler that the design keeps (architecture.md 2.7 stem, 4).
constexpr int64_t kSpxQuarterChannels = 24;
constexpr int64_t kStem2xChannels = 32;

// logits: B x D x H x W -> expected bin index under softmax over D, B x 1 x H x W, in [0, D-1].
torch::Tensor soft_argmin(const torch::Tensor& logits);

// Confidence of a disparity estimate: the probability mass that the initial cost distribution puts within
// +-1.5 bins of it. probability: B x D x H x W (softmax over D); disparity: B x 1 x H x W in bin units.
// Returns B x 1 x H x W in [0, 1]: near 1 where the cost volume had one sharp match that the refinement kept.
torch::Tensor disparity_confidence(const torch::Tensor& probability, const torch::Tensor& disparity);

class InitialDisparityImpl : public torch::nn::Module {
 public:
  explicit InitialDisparityImpl(const ModelConfig& config);
  // gev: B x G x D4 x H4 x W4 -> d0, B x 1 x H4 x W4 in 1/4-scale pixels.
  torch::Tensor forward(const torch::Tensor& gev);
  // The same d0 and the distribution it is the mean of, B x D4 x H4 x W4.
  std::pair<torch::Tensor, torch::Tensor> forward_with_probability(const torch::Tensor& gev);

  torch::nn::Conv3d classifier{nullptr};  // G -> 1, 3x3x3, no bias
};
TORCH_MODULE(InitialDisparity);

class InitialDisparityUpsamplerImpl : public torch::nn::Module {
 public:
  explicit InitialDisparityUpsamplerImpl(const ModelConfig& config);
  // d0: B x 1 x H4 x W4 (1/4-scale pixels); left_quarter: f_{l,1}, B x dim x H4 x W4; stem2x: B x 32 x H2 x W2.
  // Returns the full-resolution disparity B x 1 x H x W in full-resolution pixels.
  torch::Tensor forward(const torch::Tensor& d0, const torch::Tensor& left_quarter, const torch::Tensor& stem2x);
  // The 9 convex weights per full-resolution pixel, B x 9 x H x W (softmax over dim 1).
  torch::Tensor weights(const torch::Tensor& left_quarter, const torch::Tensor& stem2x);

  torch::nn::Sequential spx_4{nullptr};            // dim -> 24 (IN, LeakyReLU) -> 24 (IN, ReLU) at 1/4
  torch::nn::ConvTranspose2d spx_2_up{nullptr};    // 24 -> 32, to 1/2, then IN + LeakyReLU
  torch::nn::Conv2d spx_2_conv{nullptr};           // [up ; stem2x] 64 -> 64, IN + LeakyReLU
  torch::nn::ConvTranspose2d spx{nullptr};         // 64 -> 9, to full resolution
};
TORCH_MODULE(InitialDisparityUpsampler);

}  // namespace mlg_stereo
