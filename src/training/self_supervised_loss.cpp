#include "mlg_stereo/training/self_supervised_loss.hpp"

#include <stdexcept>

namespace mlg_stereo {
namespace {

namespace F = torch::nn::functional;

torch::Tensor pool3(const torch::Tensor& x) {
  return F::avg_pool2d(F::pad(x, F::PadFuncOptions({1, 1, 1, 1}).mode(torch::kReflect)),
                       F::AvgPool2dFuncOptions(3).stride(1));
}

// [B, 1, H, W]: mean over the channels of 1 - SSIM, halved and clamped to [0, 1].
torch::Tensor ssim_distance(const torch::Tensor& a, const torch::Tensor& b) {
  constexpr double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  const auto mu_a = pool3(a), mu_b = pool3(b);
  const auto var_a = pool3(a * a) - mu_a * mu_a, var_b = pool3(b * b) - mu_b * mu_b;
  const auto cov = pool3(a * b) - mu_a * mu_b;
  const auto ssim = ((2 * mu_a * mu_b + c1) * (2 * cov + c2)) / ((mu_a * mu_a + mu_b * mu_b + c1) * (var_a + var_b + c2));
  return ((1 - ssim) / 2).clamp(0, 1).mean(1, /*keepdim=*/true);
}

// Edge-aware smoothness of d / mean(d): first differences, damped where the image has edges.
torch::Tensor smoothness(const torch::Tensor& disparity, const torch::Tensor& image) {
  const auto d = disparity / (disparity.mean({2, 3}, true).abs() + 1e-3);
  auto dx = [](const torch::Tensor& t) { return (t.narrow(3, 1, t.size(3) - 1) - t.narrow(3, 0, t.size(3) - 1)).abs(); };
  auto dy = [](const torch::Tensor& t) { return (t.narrow(2, 1, t.size(2) - 1) - t.narrow(2, 0, t.size(2) - 1)).abs(); };
  const auto wx = torch::exp(-dx(image).mean(1, true)), wy = torch::exp(-dy(image).mean(1, true));
  return (dx(d) * wx).mean() + (dy(d) * wy).mean();
}

torch::Tensor masked_mean(const torch::Tensor& value, const torch::Tensor& mask) {
  return (value * mask).sum() / mask.sum().clamp_min(1.0);
}

struct ViewTerms {
  torch::Tensor photometric, smooth, left_right;
};

// The terms for one view: `own` is rebuilt from `other` through `disparity` (sampled at x - shift with
// shift = sign * disparity); `other_disparity` is the other view's, for the occlusion mask and the LR term.
ViewTerms view_terms(const torch::Tensor& own, const torch::Tensor& other, const torch::Tensor& disparity,
                     const torch::Tensor& other_disparity, double sign, const SelfSupervisedLossOptions& o) {
  torch::Tensor inside;
  const auto shift = sign * disparity;
  const auto rebuilt = sample_along_rows(other, shift, &inside);
  const auto other_here = sample_along_rows(other_disparity, shift);
  const auto disagreement = (disparity - other_here).abs();
  const auto visible = inside * (disagreement.detach() <= o.occlusion_tolerance).to(inside.scalar_type());
  return {masked_mean(photometric_error(own, rebuilt, o.ssim_share), visible), smoothness(disparity, own),
          masked_mean(disagreement, inside)};
}

void check(const torch::Tensor& image, const torch::Tensor& d, const char* what) {
  if (d.dim() != 4 || d.size(1) != 1 || d.size(0) != image.size(0) || d.size(2) != image.size(2) ||
      d.size(3) != image.size(3)) {
    throw std::invalid_argument(std::string("self_supervised_loss: ") + what + " must be [B, 1, H, W] like the images");
  }
}

}  // namespace

torch::Tensor sample_along_rows(const torch::Tensor& source, const torch::Tensor& shift, torch::Tensor* inside) {
  const auto b = source.size(0), h = source.size(2), w = source.size(3);
  const auto opts = shift.options();
  const auto xs = torch::arange(w, opts).view({1, 1, 1, w}) - shift;  // [B, 1, H, W]
  const auto ys = torch::arange(h, opts).view({1, 1, h, 1}).expand({b, 1, h, w});
  const auto grid = torch::stack({xs.squeeze(1) * (2.0 / std::max<int64_t>(w - 1, 1)) - 1.0,
                                  ys.squeeze(1) * (2.0 / std::max<int64_t>(h - 1, 1)) - 1.0},
                                 3);  // [B, H, W, 2]
  if (inside) *inside = ((xs >= 0) & (xs <= w - 1)).to(source.scalar_type()).detach();
  return F::grid_sample(source, grid.to(source.scalar_type()),
                        F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kBorder).align_corners(true));
}

torch::Tensor photometric_error(const torch::Tensor& a, const torch::Tensor& b, double ssim_share) {
  const auto l1 = (a - b).abs().mean(1, /*keepdim=*/true);
  return ssim_share * ssim_distance(a, b) + (1 - ssim_share) * l1;
}

SelfSupervisedLoss self_supervised_loss(const torch::Tensor& left, const torch::Tensor& right,
                                        const std::vector<torch::Tensor>& left_predictions,
                                        const std::vector<torch::Tensor>& right_predictions,
                                        const SelfSupervisedLossOptions& o, const SequenceLossOptions& weights) {
  if (left.dim() != 4 || left.sizes() != right.sizes() || left.size(1) != 3) {
    throw std::invalid_argument("self_supervised_loss: left and right must be [B, 3, H, W] of one size");
  }
  if (left_predictions.empty() || left_predictions.size() != right_predictions.size()) {
    throw std::invalid_argument("self_supervised_loss: need as many right predictions as left ones (at least one)");
  }
  const auto l = left / 255.0, r = right / 255.0;
  const auto count = static_cast<int64_t>(left_predictions.size());
  auto total = torch::zeros({}, left.options());
  SelfSupervisedLoss out;
  for (int64_t n = 0; n < count; ++n) {
    const auto& dl = left_predictions[n];
    const auto& dr = right_predictions[n];
    check(left, dl, "a left prediction");
    check(left, dr, "a right prediction");
    // Left pixel x sees the right view at x - d_L; right pixel x sees the left view at x + d_R.
    const auto a = view_terms(l, r, dl, dr, 1.0, o), b = view_terms(r, l, dr, dl, -1.0, o);
    const auto photometric = (a.photometric + b.photometric) / 2, lr = (a.left_right + b.left_right) / 2;
    const auto term = photometric + o.smoothness * (a.smooth + b.smooth) / 2 + o.left_right * lr;
    // The initial prediction is weighted 1, like the supervised loss's initial term; the iterations decay.
    total = total + (n == 0 ? 1.0 : iteration_weight(n - 1, count - 1, weights)) * term;
    if (n + 1 == count) out.photometric = photometric.detach(), out.left_right = lr.detach();
  }
  out.total = o.weight * total;
  return out;
}

}  // namespace mlg_stereo
