#include "mlg_stereo/network/correlation.hpp"

#include <algorithm>

#include "mlg_stereo/network/ops/cpu_volume_kernels.hpp"

namespace mlg_stereo {
namespace {

constexpr int64_t kBlockElements = int64_t{1} << 24;  // bounds the per-block W x W correlation matrices

// Index x - z (clamped) and validity x >= z for the shear from target to disparity indexing: W x W (x, z).
std::pair<torch::Tensor, torch::Tensor> shear_index(int64_t width, const torch::TensorOptions& options) {
  auto x = torch::arange(width, options.dtype(torch::kLong)).unsqueeze(1);
  auto z = torch::arange(width, options.dtype(torch::kLong)).unsqueeze(0);
  auto offset = x - z;
  return {offset.clamp_min(0), (offset >= 0).to(options.dtype())};
}

// Rows [y0, y0 + rows) of both feature maps -> per-group target-indexed correlation sums,
// B x G x rows x W (x) x W (x').
torch::Tensor row_block_products(const torch::Tensor& left, const torch::Tensor& right, int64_t groups,
                                 int64_t y0, int64_t rows) {
  const auto b = left.size(0), c = left.size(1), w = left.size(3), cg = c / groups;
  auto l = left.narrow(2, y0, rows).reshape({b, groups, cg, rows, w}).permute({0, 1, 3, 4, 2});  // .. x W x cg
  auto r = right.narrow(2, y0, rows).reshape({b, groups, cg, rows, w}).permute({0, 1, 3, 2, 4});  // .. x cg x W
  auto products = torch::bmm(l.reshape({b * groups * rows, w, cg}), r.reshape({b * groups * rows, cg, w}));
  return products.view({b, groups, rows, w, w});
}

}  // namespace

CorrelationVolumes correlation_volumes(const torch::Tensor& left, const torch::Tensor& right, int64_t groups,
                                       int64_t rows_per_block) {
  TORCH_CHECK(left.dim() == 4 && left.sizes() == right.sizes(), "correlation_volumes: left ", left.sizes(),
              " and right ", right.sizes(), " must be equal B x C x H x W");
  TORCH_CHECK(groups > 0 && left.size(1) % groups == 0, "correlation_volumes: ", left.size(1),
              " channels are not divisible into ", groups, " groups");
  if (rows_per_block <= 0 && cpu_volume_kernels_apply({left, right})) return direct_correlation_volumes(left, right, groups);
  const auto b = left.size(0), h = left.size(2), w = left.size(3);
  const double channels_per_group = static_cast<double>(left.size(1) / groups);
  if (rows_per_block <= 0) rows_per_block = std::max<int64_t>(1, kBlockElements / (b * groups * w * w));

  CorrelationVolumes out;
  out.group_all_pairs = torch::empty({b, groups, w, h, w}, left.options());
  out.all_pairs = torch::empty({b, h, w, w}, left.options());
  const auto [index, valid] = shear_index(w, left.options());
  for (int64_t y0 = 0; y0 < h; y0 += rows_per_block) {
    const auto rows = std::min(rows_per_block, h - y0);
    auto products = row_block_products(left, right, groups, y0, rows);  // B x G x rows x W x W'
    out.all_pairs.narrow(1, y0, rows).copy_(products.sum(1));
    // Disparity indexing: sheared[.., x, z] = products[.., x, x - z], zero where x < z.
    auto sheared = products.gather(-1, index.expand_as(products)) * (valid / channels_per_group);
    out.group_all_pairs.narrow(3, y0, rows).copy_(sheared.permute({0, 1, 4, 2, 3}));  // B x G x Z x rows x W
  }
  return out;
}

torch::Tensor group_wise_correlation(const torch::Tensor& group_all_pairs, int64_t disparity_bins) {
  TORCH_CHECK(disparity_bins > 0 && disparity_bins <= group_all_pairs.size(2), "group_wise_correlation: ",
              disparity_bins, " bins requested from a volume with ", group_all_pairs.size(2));
  return group_all_pairs.narrow(2, 0, disparity_bins);
}

}  // namespace mlg_stereo
