// The LCV as the recurrent unit sees it: GEV and all-pairs-correlation pyramids, and the lookup around the
// current disparity (architecture.md 3.3 "Pyramids" and 5.2 step 2).
#pragma once

#include <vector>

#include <torch/torch.h>

namespace mlg_stereo {

struct CombinedGeometryVolume {
  std::vector<torch::Tensor> geometry;   // level l: B x G x (D4 / 2^l) x H4 x W4
  std::vector<torch::Tensor> all_pairs;  // level l: B x H4 x W4 x (W4 / 2^l), indexed by target column x'
};

// gev: B x G x D4 x H4 x W4; apc: B x H4 x W4 x W4. Level l+1 averages pairs of bins (stride 2) of level l.
CombinedGeometryVolume build_combined_volume(const torch::Tensor& gev, const torch::Tensor& apc, int64_t levels);

// disparity: B x 1 x H4 x W4 (1/4-scale pixels). Taps at d/2^l + k and (x - d)/2^l + k for k in [-R, R],
// linear interpolation, zero outside the volume. Returns B x levels*(G+1)*(2R+1) x H4 x W4 ordered
// [GEV_0 (group-major), APC_0, GEV_1, APC_1, ...].
torch::Tensor lookup_combined_volume(const CombinedGeometryVolume& volume, const torch::Tensor& disparity,
                                     int64_t radius);

}  // namespace mlg_stereo
