// LGRU disparity head (architecture.md 5.2 step 7): IGEV's DispHead, the residual disparity from h_1.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace mlg_stereo {

class DisparityHeadImpl : public torch::nn::Module {
 public:
  // hidden_channels: IGEV's DispHead has 256 (ModelConfig::head_dim).
  DisparityHeadImpl(int64_t input_dim, int64_t hidden_channels);
  // hidden: B x Ch x H4 x W4 -> delta d: B x 1 x H4 x W4 (1/4-scale px).
  torch::Tensor forward(const torch::Tensor& hidden);

 private:
  torch::nn::Conv2d conv1_{nullptr};
  torch::nn::Conv2d conv2_{nullptr};
};
TORCH_MODULE(DisparityHead);

// conv2d(x, weight, bias, padding 1) for one output channel (weight 1 x C x 3 x 3) as a 1x1 convolution to the
// nine taps and a shifted sum: oneDNN runs a one-channel 3x3 convolution at a fraction of its speed
// (256 -> 1 at 160 x 120: 9.1 ms against 3.7 ms this way, once per LGRU iteration).
torch::Tensor one_channel_conv3x3(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias);

}  // namespace mlg_stereo
