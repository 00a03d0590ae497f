// The Local-Global Cost Volume (architecture.md 3, 4): GAPC and APC from the 1/4-scale features; the local
// branch (GWC -> hourglass -> GEV, its pyramid with the APC, initial disparity) and the global branch (GCV).
#pragma once

#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/combined_geometry_volume.hpp"
#include "mlg_stereo/network/global_cost_volume.hpp"
#include "mlg_stereo/network/initial_disparity.hpp"
#include "mlg_stereo/network/local_cost_volume.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/network/stage_timer.hpp"

namespace mlg_stereo {

struct LocalGlobalCostVolumeOutput {
  torch::Tensor geometry_volume;     // GEV: B x G x D4 x H4 x W4
  CombinedGeometryVolume combined;   // config.levels levels of GEV and APC
  torch::Tensor initial_disparity;   // d0: B x 1 x H4 x W4, 1/4-scale pixels in [0, D4 - 1]
  torch::Tensor initial_probability;  // the distribution d0 is the mean of: B x D4 x H4 x W4
  torch::Tensor global_cost_volume;  // GCV: (B*H4*W4) x L x C
};

class LocalGlobalCostVolumeImpl : public torch::nn::Module {
 public:
  explicit LocalGlobalCostVolumeImpl(const ModelConfig& config);
  // left, right: 4 feature levels (1/4, 1/8, 1/16, 1/32), config.feature_dim channels each;
  // disparity_bins = D4 (multiple of 8, <= W4). timer (optional) gets the stages local_cost_volume,
  // initial_disparity and global_cost_volume.
  LocalGlobalCostVolumeOutput forward(const std::vector<torch::Tensor>& left, const std::vector<torch::Tensor>& right,
                                      int64_t disparity_bins, StageTimer* timer = nullptr);
  // d0 (B x 1 x H4 x W4) -> full resolution B x 1 x H x W in full-resolution pixels, for L_init.
  // stem2x: B x 32 x H/2 x W/2.
  torch::Tensor upsample_initial(const torch::Tensor& d0, const torch::Tensor& left_feature_quarter,
                                 const torch::Tensor& stem2x);

  LocalCostVolume local_volume{nullptr};
  InitialDisparity initial_disparity{nullptr};
  InitialDisparityUpsampler upsampler{nullptr};
  GlobalCostVolume global_volume{nullptr};
  int64_t groups, levels;
  int64_t chunk_pixels = 16384;  // free: pixels per GCV embedding/compression chunk
};
TORCH_MODULE(LocalGlobalCostVolume);

}  // namespace mlg_stereo
