// LGRU, the Local-Global Guided Recurrent Unit (architecture.md 5): per iteration, lookup of the local volume,
// global guidance from the GCV, motion encoding, the selective 3-level ConvGRU and the disparity head; plus the
// spatial upsampler. Checkpoint keys: guidance.*, motion_encoder.*, gru04.*, gru08.*, gru16.*,
// context_zqr.{0,1,2}.* (paper biases only), cam.*, sam.*, disparity_head.*, upsampler.*.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/channel_spatial_attention.hpp"
#include "mlg_stereo/network/combined_geometry_volume.hpp"
#include "mlg_stereo/network/disparity_head.hpp"
#include "mlg_stereo/network/disparity_upsampler.hpp"
#include "mlg_stereo/network/global_guidance.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/network/motion_encoder.hpp"
#include "mlg_stereo/network/selective_conv_gru.hpp"

namespace mlg_stereo {

// Everything the iterations share. Level i = 0, 1, 2 is scale 1/4, 1/8, 1/16.
struct LgruState {
  std::vector<torch::Tensor> hidden;      // h_i: B x Ch x H/s x W/s, updated by every iteration
  std::vector<torch::Tensor> attention;   // A_i = SAM(c_i): B x 1 x H/s x W/s
  std::vector<GruContextBias> biases;     // (cz, cr, ch)_i, each B x Ch x H/s x W/s (gru_context_bias only)
  std::vector<torch::Tensor> context;     // CAM(c_i) c_i, concatenated into the GRU input (!gru_context_bias only)
  GuidanceMemory memory;                  // K_g, V_g: (B*H4*W4) x L x Cq
};

class LocalGlobalRecurrentUnitImpl : public torch::nn::Module {
 public:
  static constexpr int64_t kLevels = 3;

  explicit LocalGlobalRecurrentUnitImpl(const ModelConfig& config);

  // context_features: 3 raw context-head outputs, B x 2*Ch x H/s x W/s (s = 4, 8, 16), split here into
  // h0 = tanh(first Ch) and c = relu(rest). global_cost_volume: (B*H4*W4) x L x C.
  LgruState prepare(const std::vector<torch::Tensor>& context_features, const torch::Tensor& global_cost_volume);

  // One iteration: disparity B x 1 x H4 x W4 (1/4-scale px, detached here as in IGEV) -> updated disparity.
  torch::Tensor iterate(LgruState& state, const CombinedGeometryVolume& volume, const torch::Tensor& disparity);

  // The same iteration on an already looked-up volume, lookup: B x lookup_channels x H4 x W4.
  torch::Tensor iterate_with_lookup(LgruState& state, const torch::Tensor& lookup, const torch::Tensor& disparity);

  // disparity: B x 1 x H4 x W4 (1/4-scale px) -> B x 1 x H x W (full-resolution px). stem2x: B x 32 x H/2 x W/2.
  torch::Tensor upsample(const LgruState& state, const torch::Tensor& disparity, const torch::Tensor& stem2x);

 private:
  // The GRU input x of each level, context first when it is concatenated.
  torch::Tensor gru_input(const LgruState& state, int64_t level, std::vector<torch::Tensor> inputs) const;
  GruContextBias bias(const LgruState& state, int64_t level) const;

  ModelConfig config_;
  GlobalGuidance guidance_{nullptr};
  MotionEncoder motion_encoder_{nullptr};
  SelectiveConvGru gru04_{nullptr};
  SelectiveConvGru gru08_{nullptr};
  SelectiveConvGru gru16_{nullptr};
  torch::nn::ModuleList context_zqr_{nullptr};
  ChannelAttentionEnhancement cam_{nullptr};
  SpatialAttentionExtractor sam_{nullptr};
  DisparityHead disparity_head_{nullptr};
  DisparityUpsampler upsampler_{nullptr};
};
TORCH_MODULE(LocalGlobalRecurrentUnit);

}  // namespace mlg_stereo
