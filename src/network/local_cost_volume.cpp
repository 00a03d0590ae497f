#include "mlg_stereo/network/local_cost_volume.hpp"

namespace mlg_stereo {

LocalCostVolumeImpl::LocalCostVolumeImpl(const ModelConfig& config) {
  BasicConv3dOptions stem;
  stem.in_channels = config.groups;
  stem.out_channels = config.groups;
  corr_stem = register_module("corr_stem", BasicConv3d(stem));
  feature_att = register_module("feature_att", FeatureAttention(config.groups, config.feature_dim));
  hourglass = register_module("hourglass", Hourglass(config.groups, config.feature_dim));
}

torch::Tensor LocalCostVolumeImpl::forward(const torch::Tensor& gwc, const std::vector<torch::Tensor>& left) {
  TORCH_CHECK(gwc.dim() == 5 && gwc.size(2) % 8 == 0 && gwc.size(3) % 8 == 0 && gwc.size(4) % 8 == 0,
              "LocalCostVolume: the hourglass halves D, H and W three times; got ", gwc.sizes());
  TORCH_CHECK(!left.empty(), "LocalCostVolume: no left features");
  auto volume = feature_att->forward(corr_stem->forward(gwc), left[0]);
  return hourglass->forward(volume, left);
}

}  // namespace mlg_stereo
