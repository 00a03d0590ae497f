// MGFN (architecture.md 2): one DINOv2 shared by full-resolution windows (25% overlap), half-resolution
// windows (50% overlap) and the whole image; a fusion network to a 1/4..1/32 pyramid; image, context heads.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/feature_fusion_network.hpp"
#include "mlg_stereo/network/feature_heads.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/network/quarter_stem.hpp"
#include "mlg_stereo/network/stage_timer.hpp"
#include "mlg_stereo/network/vision_transformer.hpp"

namespace mlg_stereo {

struct MgfnOutput {
  std::vector<torch::Tensor> left, right;  // 4 levels, B x dim x H/s x W/s, s = 4, 8, 16, 32
  std::vector<torch::Tensor> context;      // left only, 3 levels (s = 4, 8, 16), B x 2Ch x H/s x W/s, raw
  torch::Tensor stem2x;                    // B x 32 x H/2 x W/2
};

class MultiGranularityFeatureNetworkImpl : public torch::nn::Module {
 public:
  explicit MultiGranularityFeatureNetworkImpl(const ModelConfig& config);

  // left_vit, right_vit: B x 3 x H x W ImageNet-normalised; left_cnn, right_cnn: B x 3 x H x W in [-1, 1]
  // (right_cnn is read only with a quarter stem). H and W are multiples of 32.
  MgfnOutput forward(const torch::Tensor& left_vit, const torch::Tensor& right_vit, const torch::Tensor& left_cnn,
                     const torch::Tensor& right_cnn, StageTimer* timer = nullptr);

  VisionTransformer backbone{nullptr};
  FeatureFusionNetwork fusion{nullptr};
  torch::nn::ModuleList image_heads{nullptr}, context_heads{nullptr};
  Stem stem{nullptr};
  QuarterStem quarter_stem{nullptr};  // only when config.stem4_channels > 0

 private:
  VitFeatures encode(const torch::Tensor& images, StageTimer* timer);  // images: 2B x 3 x H x W
  std::array<torch::Tensor, 4> encode_full_image(const torch::Tensor& image0);

  ModelConfig config_;
};
TORCH_MODULE(MultiGranularityFeatureNetwork);

}  // namespace mlg_stereo
