// LGRU spatial upsampling (architecture.md 5.2 step 8): IGEV's upsample_disp with Selective-IGEV's 0.25 mask
// scale. The hidden state h_1 and the 1/2-scale stem features predict, for every full-resolution pixel, softmax
// weights over the 3x3 neighbourhood of its 1/4-scale parent (context_upsample).
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace mlg_stereo {

class DisparityUpsamplerImpl : public torch::nn::Module {
 public:
  static constexpr int64_t kMaskChannels = 32;  // IGEV mask_feat_4 width
  static constexpr int64_t kStemChannels = 32;  // IGEV stem_2 width
  static constexpr int64_t kTaps = 9;           // 3x3 neighbourhood
  static constexpr int64_t kScale = 4;          // 1/4 scale -> full resolution

  explicit DisparityUpsamplerImpl(int64_t hidden_dim);

  // hidden h_1: B x Ch x H4 x W4 -> softmax weights B x 9 x H x W. stem2x: B x 32 x H/2 x W/2.
  torch::Tensor weights(const torch::Tensor& hidden, const torch::Tensor& stem2x);

  // disparity: B x 1 x H4 x W4 (1/4-scale px) -> B x 1 x H x W (full-resolution px).
  torch::Tensor forward(const torch::Tensor& hidden, const torch::Tensor& disparity, const torch::Tensor& stem2x);

 private:
  torch::nn::Conv2d mask_conv_{nullptr};
  torch::nn::ConvTranspose2d up_conv_{nullptr};  // IGEV Conv2x: deconv + BN + LeakyReLU ...
  torch::nn::BatchNorm2d up_norm_{nullptr};
  torch::nn::Conv2d fuse_conv_{nullptr};         // ... concat stem2x, conv + BN + LeakyReLU
  torch::nn::BatchNorm2d fuse_norm_{nullptr};
  torch::nn::ConvTranspose2d weight_conv_{nullptr};
};
TORCH_MODULE(DisparityUpsampler);

}  // namespace mlg_stereo
