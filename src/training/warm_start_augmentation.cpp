#include "mlg_stereo/training/warm_start_augmentation.hpp"

#include <algorithm>
#include <cmath>

namespace F = torch::nn::functional;

namespace mlg_stereo {
namespace {

int64_t draw(at::Generator& generator, int64_t lo, int64_t hi) {  // uniform integer in [lo, hi]
  return torch::randint(lo, hi + 1, {1}, generator, torch::kLong).item<int64_t>();
}

// Moves one sample's map by (dy, dx) px; what comes in from outside the image is unknown (NaN).
torch::Tensor shifted(const torch::Tensor& map, int64_t dy, int64_t dx) {
  const auto h = map.size(-2), w = map.size(-1);
  auto out = torch::full_like(map, NAN);
  const auto ys = std::max<int64_t>(0, -dy), yd = std::max<int64_t>(0, dy), xs = std::max<int64_t>(0, -dx),
             xd = std::max<int64_t>(0, dx);
  const auto rows = h - std::abs(dy), cols = w - std::abs(dx);
  if (rows <= 0 || cols <= 0) return out;
  out.narrow(-2, yd, rows).narrow(-1, xd, cols).copy_(map.narrow(-2, ys, rows).narrow(-1, xs, cols));
  return out;
}

// Box blur over the known values only (unknown ones neither count nor spread).
torch::Tensor blurred(const torch::Tensor& map, int64_t kernel) {
  if (kernel <= 1) return map;
  const auto known = torch::isfinite(map).to(map.dtype());
  const auto pool = F::AvgPool2dFuncOptions(kernel).stride(1).padding(kernel / 2);
  const auto sum = F::avg_pool2d(torch::nan_to_num(map, 0.0), pool), weight = F::avg_pool2d(known, pool);
  return torch::where(known > 0, sum / weight.clamp_min(1e-6), map);
}

}  // namespace

torch::Tensor previous_frame_like(const torch::Tensor& disparity, const torch::Tensor& valid,
                                  const WarmStartAugmentation& o, at::Generator& generator) {
  torch::NoGradGuard no_grad;
  TORCH_CHECK(disparity.dim() == 4 && disparity.size(1) == 1 && valid.sizes() == disparity.sizes(),
              "previous_frame_like: expected B x 1 x H x W disparity and valid, got ", disparity.sizes(), " and ",
              valid.sizes());
  const auto cpu = disparity.to(torch::kCPU, torch::kFloat);
  auto truth = torch::where(valid.to(torch::kCPU) > 0.5, cpu, torch::full_like(cpu, NAN));
  std::vector<torch::Tensor> samples;
  for (int64_t b = 0; b < truth.size(0); ++b) {
    auto d = shifted(truth[b], draw(generator, -o.max_shift, o.max_shift), draw(generator, -o.max_shift, o.max_shift));
    d = blurred(d.unsqueeze(0), 2 * draw(generator, 0, std::max<int64_t>(0, o.max_blur / 2)) + 1).squeeze(0);
    d = d + torch::randn(d.sizes(), generator, torch::kFloat) * o.noise_px;
    // Holes in 8x8 cells, as a previous result with invalid regions.
    const auto cells = torch::rand({1, 1, (d.size(-2) + 7) / 8, (d.size(-1) + 7) / 8}, generator) < o.hole_fraction;
    const auto holes = F::interpolate(cells.to(torch::kFloat), F::InterpolateFuncOptions().scale_factor(
                                                                     std::vector<double>{8.0, 8.0}).mode(torch::kNearest))
                           .squeeze(0)
                           .narrow(-2, 0, d.size(-2))
                           .narrow(-1, 0, d.size(-1));
    samples.push_back(torch::where(holes > 0.5, torch::full_like(d, NAN), d));
  }
  return torch::stack(samples).to(disparity.device(), disparity.scalar_type());
}

}  // namespace mlg_stereo
