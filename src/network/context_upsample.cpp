#include "mlg_stereo/network/context_upsample.hpp"

namespace F = torch::nn::functional;

namespace mlg_stereo {

torch::Tensor context_upsample(const torch::Tensor& disparity, const torch::Tensor& weights) {
  const auto b = disparity.size(0), h = disparity.size(2), w = disparity.size(3);
  const auto big_h = weights.size(2), big_w = weights.size(3);
  TORCH_CHECK(big_h % h == 0 && big_w % w == 0 && big_h / h == big_w / w,
              "context_upsample: weights ", weights.sizes(), " are not an integer multiple of ", disparity.sizes());
  // 3x3 neighbourhood of every low-resolution pixel, zero outside: B x 9 x h x w.
  auto patches = F::unfold(disparity, F::UnfoldFuncOptions({3, 3}).padding(1)).view({b, 9, h, w});
  auto nearest = F::interpolate(patches, F::InterpolateFuncOptions()
                                             .size(std::vector<int64_t>{big_h, big_w})
                                             .mode(torch::kNearest));  // B x 9 x H x W
  return (nearest * weights).sum(1, /*keepdim=*/true);
}

}  // namespace mlg_stereo
