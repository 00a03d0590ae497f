#include "mlg_stereo/network/combined_geometry_volume.hpp"

namespace mlg_stereo {
namespace {

// Averages pairs of neighbouring entries (stride 2) along `axis`; an odd last entry is dropped, as
// avg_pool with kernel 2 does.
torch::Tensor pool_pairs(const torch::Tensor& volume, int64_t axis) {
  const auto half = volume.size(axis) / 2;
  auto shape = volume.sizes().vec();
  shape[axis] = half;
  shape.insert(shape.begin() + axis + 1, 2);
  return volume.narrow(axis, 0, 2 * half).reshape(shape).mean(axis + 1);
}

// Linear interpolation of `volume` along `axis` at position + k, k in [-radius, radius], in integer-index
// units with zeros outside [0, size - 1]: what grid_sample(align_corners=true, padding zeros) gives on a
// 1-row strip. position has volume's rank with size 1 at `axis` (and possibly elsewhere, broadcast); the
// result has volume's shape with 2R+1 at `axis`.
torch::Tensor linear_taps(const torch::Tensor& volume, const torch::Tensor& position, int64_t axis,
                          int64_t radius) {
  const auto size = volume.size(axis), taps = 2 * radius + 1;
  auto lower = position.floor();
  auto frac = (position - lower).to(volume.scalar_type());
  std::vector<int64_t> offset_shape(static_cast<size_t>(volume.dim()), 1);
  offset_shape[axis] = taps + 1;  // both neighbours of every tap: lower + k and lower + k + 1
  auto index = lower.to(torch::kLong) + torch::arange(-radius, radius + 2, position.options().dtype(torch::kLong))
                                            .view(offset_shape);
  auto inside = ((index >= 0) & (index < size)).to(volume.scalar_type());
  auto gather_shape = volume.sizes().vec();
  gather_shape[axis] = taps + 1;
  auto values = volume.gather(axis, index.clamp(0, size - 1).expand(gather_shape)) * inside;
  return values.narrow(axis, 0, taps) * (1 - frac) + values.narrow(axis, 1, taps) * frac;
}

// GEV level: B x G x D x H x W sampled at disparity / scale + k -> B x (G * (2R+1)) x H x W, group-major.
torch::Tensor lookup_geometry(const torch::Tensor& gev, const torch::Tensor& disparity, double scale,
                              int64_t radius) {
  const auto b = gev.size(0), h = gev.size(3), w = gev.size(4);
  auto position = (disparity / scale).unsqueeze(1);  // B x 1 x 1 x H x W, broadcast over the groups
  return linear_taps(gev, position, 2, radius).reshape({b, -1, h, w});
}

// APC level: B x H x W x W' sampled at (x - disparity) / scale + k -> B x (2R+1) x H x W.
torch::Tensor lookup_all_pairs(const torch::Tensor& apc, const torch::Tensor& disparity, double scale,
                               int64_t radius) {
  const auto w = apc.size(2);
  auto column = torch::arange(w, disparity.options()).view({1, 1, w});
  auto position = ((column - disparity.squeeze(1)) / scale).unsqueeze(-1);  // B x H x W x 1
  return linear_taps(apc, position, 3, radius).permute({0, 3, 1, 2});
}

}  // namespace

CombinedGeometryVolume build_combined_volume(const torch::Tensor& gev, const torch::Tensor& apc, int64_t levels) {
  TORCH_CHECK(gev.dim() == 5 && apc.dim() == 4, "build_combined_volume: expected GEV B x G x D x H x W and APC ",
              "B x H x W x W, got ", gev.sizes(), " and ", apc.sizes());
  TORCH_CHECK(levels >= 1, "build_combined_volume: levels must be positive, got ", levels);
  CombinedGeometryVolume volume;
  volume.geometry.push_back(gev);
  volume.all_pairs.push_back(apc);
  for (int64_t level = 1; level < levels; ++level) {
    volume.geometry.push_back(pool_pairs(volume.geometry.back(), 2));
    volume.all_pairs.push_back(pool_pairs(volume.all_pairs.back(), 3));
  }
  return volume;
}

torch::Tensor lookup_combined_volume(const CombinedGeometryVolume& volume, const torch::Tensor& disparity,
                                     int64_t radius) {
  TORCH_CHECK(!volume.geometry.empty() && volume.geometry.size() == volume.all_pairs.size(),
              "lookup_combined_volume: empty or inconsistent pyramid");
  TORCH_CHECK(disparity.dim() == 4 && disparity.size(1) == 1, "lookup_combined_volume: disparity must be ",
              "B x 1 x H x W, got ", disparity.sizes());
  std::vector<torch::Tensor> parts;
  double scale = 1.0;
  for (size_t level = 0; level < volume.geometry.size(); ++level, scale *= 2.0) {
    parts.push_back(lookup_geometry(volume.geometry[level], disparity, scale, radius));
    parts.push_back(lookup_all_pairs(volume.all_pairs[level], disparity, scale, radius));
  }
  return torch::cat(parts, 1);  // B x levels*(G+1)*(2R+1) x H x W
}

}  // namespace mlg_stereo
