#include "mlg_stereo/network/local_global_cost_volume.hpp"

#include <tuple>

#include "mlg_stereo/network/correlation.hpp"

namespace mlg_stereo {

LocalGlobalCostVolumeImpl::LocalGlobalCostVolumeImpl(const ModelConfig& config)
    : groups(config.groups), levels(config.levels) {
  local_volume = register_module("local_volume", LocalCostVolume(config));
  initial_disparity = register_module("initial_disparity", InitialDisparity(config));
  upsampler = register_module("upsampler", InitialDisparityUpsampler(config));
  global_volume = register_module("global_volume", GlobalCostVolume(config));
}

LocalGlobalCostVolumeOutput LocalGlobalCostVolumeImpl::forward(const std::vector<torch::Tensor>& left,
                                                               const std::vector<torch::Tensor>& right,
                                                               int64_t disparity_bins, StageTimer* timer) {
  TORCH_CHECK(left.size() == 4 && right.size() == 4, "LocalGlobalCostVolume: expected 4 feature levels per side");
  const auto width = left[0].size(3);
  TORCH_CHECK(disparity_bins > 0 && disparity_bins % 8 == 0 && disparity_bins <= width, "LocalGlobalCostVolume: ",
              "disparity_bins must be a positive multiple of 8 and at most W4 = ", width, ", got ", disparity_bins);
  auto correlation = correlation_volumes(left[0], right[0], groups);  // GAPC B x G x W4 x H4 x W4, APC
  LocalGlobalCostVolumeOutput out;
  out.geometry_volume = local_volume->forward(group_wise_correlation(correlation.group_all_pairs, disparity_bins), left);
  out.combined = build_combined_volume(out.geometry_volume, correlation.all_pairs, levels);
  mark_stage(timer, "local_cost_volume");
  std::tie(out.initial_disparity, out.initial_probability) = initial_disparity->forward_with_probability(out.geometry_volume);
  mark_stage(timer, "initial_disparity");
  out.global_cost_volume = global_volume->forward(correlation.group_all_pairs, left[0], chunk_pixels);
  mark_stage(timer, "global_cost_volume");
  return out;
}

torch::Tensor LocalGlobalCostVolumeImpl::upsample_initial(const torch::Tensor& d0,
                                                          const torch::Tensor& left_feature_quarter,
                                                          const torch::Tensor& stem2x) {
  return upsampler->forward(d0, left_feature_quarter, stem2x);
}

}  // namespace mlg_stereo
