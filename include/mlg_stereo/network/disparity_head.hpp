// LGRU disparity head (architecture.md 5.2 step 7): IGEV's DispHead, the residual disparity from h_1.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace mlg_stereo {

class DisparityHeadImpl : public torch::nn::Module {
 public:
  static constexpr int64_t kHiddenChannels = 256;  // IGEV DispHead

  explicit DisparityHeadImpl(int64_t input_dim);
  // hidden: B x Ch x H4 x W4 -> delta d: B x 1 x H4 x W4 (1/4-scale px).
  torch::Tensor forward(const torch::Tensor& hidden);

 private:
  torch::nn::Conv2d conv1_{nullptr};
  torch::nn::Conv2d conv2_{nullptr};
};
TORCH_MODULE(DisparityHead);

}  // namespace mlg_stereo
