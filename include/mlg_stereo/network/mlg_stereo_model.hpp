// The whole MLG-Stereo network: MGFN -> LGCV -> initial disparity -> LGRU iterations -> full resolution.
#pragma once

#include <vector>

#include <functional>

#include <torch/torch.h>

#include "mlg_stereo/network/local_global_cost_volume.hpp"
#include "mlg_stereo/network/local_global_recurrent_unit.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/network/multi_granularity_feature_network.hpp"
#include "mlg_stereo/network/stage_timer.hpp"

namespace mlg_stereo {

// Chosen per call; none of these needs other weights.
struct RunSettings {
  RunSettings() = default;
  RunSettings(int64_t iterations_, int64_t max_disparity_, bool training_outputs_ = false)
      : iterations(iterations_), max_disparity(max_disparity_), training_outputs(training_outputs_) {}

  int64_t iterations = 32;        // 1..64
  int64_t max_disparity = 192;    // multiple of 32 up to 768, clamped to what the width allows
  bool training_outputs = false;  // also return the upsampled initial disparity and every iteration
  // Anytime refinement: asked with 0 just before the first iteration (the answer is ignored: one iteration
  // always runs), then after each iteration with the number done; true ends the refinement there. Unset: all
  // `iterations`.
  std::function<bool(int64_t)> stop_after = nullptr;
  // Warm start (streams): B x 1 x H0 x W0 disparity in input px of the unpadded input, NaN where there is
  // none (a previous frame's result). The iterations start from its 1/4-scale mean in each 4x4 cell that is at
  // least half covered, from the network's own d0 elsewhere. Undefined: d0 everywhere.
  torch::Tensor initial_disparity;
  // Stop refining once an iteration moves the disparity by less than this on average (input px); 0 = never.
  double convergence_px = 0;
  // CPU inference: the feature network (backbone, fusion, heads) runs under bf16 autocast, its convolutions
  // and matrix products in bf16 through oneDNN; its outputs return to fp32 for the cost volumes and the
  // iterations, where bf16 measured slower and disparities need fp32 (common/cpu_autocast.hpp). The final
  // upsampler's convolutions run in bf16 too (its mask's softmax and the weighted sum in fp32).
  bool bf16_features = false;
};

struct MlgStereoOutput {
  torch::Tensor disparity;                 // B x 1 x H0 x W0, input pixels, left view
  torch::Tensor confidence;                // B x 1 x H0 x W0 in [0, 1] (disparity_confidence), not in training
  torch::Tensor initial;                   // training_outputs: upsampled d0, B x 1 x H0 x W0
  std::vector<torch::Tensor> iterations;   // training_outputs: each iteration upsampled, B x 1 x H0 x W0
  int64_t max_disparity_used = 0;          // 4 * D4 after clamping
  int64_t iterations_used = 0;             // fewer than requested when stop_after or convergence ended it
  double last_update_px = -1;              // mean |update| of the last iteration, input px (-1: not measured)
};

// Inputs are padded to multiples of 32 with replicate padding split evenly between the sides (IGEV's
// InputPadder) and the output is cropped back.
struct Padding {
  int64_t top = 0, bottom = 0, left = 0, right = 0;
  static Padding to_multiple(int64_t height, int64_t width, int64_t multiple);
  torch::Tensor pad(const torch::Tensor& x) const;
  torch::Tensor unpad(const torch::Tensor& x) const;
};

// D4 for a requested max_disparity at a padded width: min(max_disparity / 4, W / 4), rounded down to a
// multiple of 8 (the hourglass halves the disparity axis three times), at least 8.
int64_t disparity_bins(int64_t max_disparity, int64_t padded_width);

class MlgStereoImpl : public torch::nn::Module {
 public:
  explicit MlgStereoImpl(const ModelConfig& config);

  // left, right: B x 3 x H0 x W0 RGB in [0, 255], H0, W0 >= 64. Throws c10::Error / std::invalid_argument
  // on bad shapes or settings.
  MlgStereoOutput forward(const torch::Tensor& left, const torch::Tensor& right, const RunSettings& settings,
                          StageTimer* timer = nullptr);

  const ModelConfig& config() const { return config_; }

  MultiGranularityFeatureNetwork feature_network{nullptr};
  LocalGlobalCostVolume cost_volume{nullptr};
  LocalGlobalRecurrentUnit recurrent_unit{nullptr};

 private:
  // The padded images' features, in fp32 whether or not `bf16` ran them under CPU autocast.
  MgfnOutput extract_features(const torch::Tensor& left, const torch::Tensor& right, bool bf16, StageTimer* timer);
  // The final disparity at the input's (padded) size, the upsampler's convolutions under CPU bf16 autocast when
  // `bf16`: B x 1 x H x W.
  torch::Tensor upsample_final(const LgruState& state, const torch::Tensor& disparity, const torch::Tensor& stem2x,
                               bool bf16);

  ModelConfig config_;
};
TORCH_MODULE(MlgStereo);

void validate_run_settings(const RunSettings& settings);

// The start of the iterations for RunSettings::initial_disparity: `initial` (B x 1 x H0 x W0, input px, NaN =
// none) padded as the input is, averaged over each 4x4 cell and divided by 4, clamped to the volume's
// [0, bins - 1]; cells with less than half of their pixels known, cells where it differs from `network_d0`
// (B x 1 x H4 x W4) by more than kWarmStartTolerance input px, and everything where initial is undefined take
// network_d0.
constexpr double kWarmStartTolerance = 8.0;
torch::Tensor warm_start_disparity(const torch::Tensor& initial, const Padding& padding,
                                   const torch::Tensor& network_d0, int64_t bins);

}  // namespace mlg_stereo
