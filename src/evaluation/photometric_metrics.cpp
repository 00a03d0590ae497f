#include "mlg_stereo/evaluation/photometric_metrics.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "mlg_stereo/evaluation/hole_filling.hpp"

namespace mlg_stereo {
namespace {

torch::Tensor plane(const torch::Tensor& t, const char* what) {
  if (t.dim() != 2) throw std::invalid_argument(std::string("photometric_metrics: ") + what + " must be [H, W]");
  return t.to(torch::kCPU, torch::kFloat).contiguous();
}

}  // namespace

torch::Tensor fill_holes_with_background(const torch::Tensor& disparity) {
  auto out = plane(disparity, "disparity").clone();
  fill_holes_from_background(out.data_ptr<float>(), static_cast<int>(out.size(1)), static_cast<int>(out.size(0)),
                             /*extrapolate_columns=*/false);
  return out;
}

PhotometricMetrics photometric_metrics(const torch::Tensor& left_grey, const torch::Tensor& right_grey,
                                       const torch::Tensor& disparity, const torch::Tensor& right_disparity,
                                       double tolerance) {
  const auto l = plane(left_grey, "left"), r = plane(right_grey, "right");
  const auto d = plane(disparity, "disparity"), dr = plane(right_disparity, "right disparity");
  if (l.sizes() != r.sizes() || l.sizes() != d.sizes() || l.sizes() != dr.sizes())
    throw std::invalid_argument("photometric_metrics: images and disparities differ in size");
  const auto filled = fill_holes_with_background(d);
  const int64_t h = l.size(0), w = l.size(1);
  const float *pl = l.data_ptr<float>(), *pr = r.data_ptr<float>(), *pd = d.data_ptr<float>();
  const float *pf = filled.data_ptr<float>(), *pdr = dr.data_ptr<float>();
  double error_sum = 0;
  int64_t warped = 0, consistent = 0, estimated = 0;
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      const int64_t i = y * w + x;
      if (std::isfinite(pf[i])) {
        const double xr = static_cast<double>(x) - pf[i];
        if (xr >= 0.0 && xr <= static_cast<double>(w - 1)) {
          const auto x0 = static_cast<int64_t>(std::floor(xr));
          const int64_t x1 = std::min(x0 + 1, w - 1);
          const double t = xr - static_cast<double>(x0);
          const double value = (1.0 - t) * pr[y * w + x0] + t * pr[y * w + x1];
          error_sum += std::abs(pl[i] - value);
          ++warped;
        }
      }
      if (!std::isfinite(pd[i])) continue;
      ++estimated;
      const auto xr = static_cast<int64_t>(std::lround(static_cast<double>(x) - pd[i]));
      if (xr < 0 || xr >= w) continue;
      const float other = pdr[y * w + xr];
      if (std::isfinite(other) && std::abs(other - pd[i]) <= tolerance) ++consistent;
    }
  }
  PhotometricMetrics m;
  m.pixels = h * w;
  m.photometric_error = warped > 0 ? error_sum / static_cast<double>(warped) : std::numeric_limits<double>::quiet_NaN();
  m.lr_consistency = m.pixels > 0 ? 100.0 * static_cast<double>(consistent) / static_cast<double>(m.pixels) : 0.0;
  m.density = m.pixels > 0 ? static_cast<double>(estimated) / static_cast<double>(m.pixels) : 0.0;
  return m;
}

}  // namespace mlg_stereo
