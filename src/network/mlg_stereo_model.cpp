#include "mlg_stereo/network/mlg_stereo_model.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "mlg_stereo/common/cpu_autocast.hpp"
#include "mlg_stereo/common/setting_ranges.hpp"

namespace F = torch::nn::functional;

namespace mlg_stereo {
namespace {

// ImageNet statistics for DINOv2 and [-1, 1] for the CNN stem (architecture.md 1).
torch::Tensor normalise_vit(const torch::Tensor& rgb255) {
  auto mean = torch::tensor({0.485, 0.456, 0.406}, rgb255.options()).view({1, 3, 1, 1});
  auto std = torch::tensor({0.229, 0.224, 0.225}, rgb255.options()).view({1, 3, 1, 1});
  return (rgb255 / 255.0 - mean) / std;
}

torch::Tensor normalise_cnn(const torch::Tensor& rgb255) { return rgb255 * (2.0 / 255.0) - 1.0; }

}  // namespace

Padding Padding::to_multiple(int64_t height, int64_t width, int64_t multiple) {
  Padding p;
  const auto ph = (multiple - height % multiple) % multiple, pw = (multiple - width % multiple) % multiple;
  p.top = ph / 2;
  p.bottom = ph - p.top;
  p.left = pw / 2;
  p.right = pw - p.left;
  return p;
}

torch::Tensor Padding::pad(const torch::Tensor& x) const {
  if (top == 0 && bottom == 0 && left == 0 && right == 0) return x;
  return F::pad(x, F::PadFuncOptions({left, right, top, bottom}).mode(torch::kReplicate));
}

torch::Tensor Padding::unpad(const torch::Tensor& x) const {
  return x.slice(-2, top, x.size(-2) - bottom).slice(-1, left, x.size(-1) - right);
}

int64_t disparity_bins(int64_t max_disparity, int64_t padded_width) {
  const auto bins = std::min(max_disparity / 4, padded_width / 4);
  return std::max<int64_t>(8, bins / 8 * 8);
}

void validate_run_settings(const RunSettings& s) {
  if (s.iterations < ranges::kMinIterations || s.iterations > ranges::kMaxIterations) {
    throw std::invalid_argument("iterations must be in " + std::to_string(ranges::kMinIterations) + ".." +
                                std::to_string(ranges::kMaxIterations) + ", got " + std::to_string(s.iterations));
  }
  if (s.max_disparity < ranges::kMinNetworkDisparity || s.max_disparity > ranges::kMaxNetworkDisparity ||
      s.max_disparity % ranges::kNetworkDisparityStep != 0) {
    throw std::invalid_argument("max_disparity must be a multiple of " + std::to_string(ranges::kNetworkDisparityStep) +
                                " in " + std::to_string(ranges::kMinNetworkDisparity) + ".." +
                                std::to_string(ranges::kMaxNetworkDisparity) + ", got " +
                                std::to_string(s.max_disparity));
  }
}

torch::Tensor warm_start_disparity(const torch::Tensor& initial, const Padding& padding,
                                   const torch::Tensor& network_d0, int64_t bins) {
  if (!initial.defined()) return network_d0;
  TORCH_CHECK(initial.dim() == 4 && initial.size(1) == 1, "MLG-Stereo: initial disparity must be B x 1 x H x W, got ",
              initial.sizes());
  auto padded = padding.pad(initial.to(network_d0.options()));  // B x 1 x H x W, multiples of 32
  TORCH_CHECK(padded.size(2) == 4 * network_d0.size(2) && padded.size(3) == 4 * network_d0.size(3),
              "MLG-Stereo: initial disparity ", initial.sizes(), " does not match the input size");
  const auto known = torch::isfinite(padded) & (padded >= 0);
  const auto coverage = F::avg_pool2d(known.to(padded.dtype()), F::AvgPool2dFuncOptions(4));  // B x 1 x H4 x W4
  const auto sum = F::avg_pool2d(torch::where(known, padded, torch::zeros_like(padded)), F::AvgPool2dFuncOptions(4));
  const auto quarter = (sum / coverage.clamp_min(1e-6) / 4.0).clamp(0.0, static_cast<double>(bins - 1));
  // Only where the previous result agrees with this frame's own estimate: where the scene moved (an edge
  // shifted, an object appeared) d0 is the better start, and the iterations would not recover in time.
  const auto agrees = (quarter - network_d0).abs() <= kWarmStartTolerance / 4.0;
  return torch::where((coverage >= 0.5) & agrees, quarter, network_d0);
}

MlgStereoImpl::MlgStereoImpl(const ModelConfig& config) : config_(config) {
  config_.validate();
  feature_network = register_module("feature_network", MultiGranularityFeatureNetwork(config_));
  cost_volume = register_module("cost_volume", LocalGlobalCostVolume(config_));
  recurrent_unit = register_module("recurrent_unit", LocalGlobalRecurrentUnit(config_));
}

MgfnOutput MlgStereoImpl::extract_features(const torch::Tensor& l, const torch::Tensor& r, bool bf16,
                                           StageTimer* timer) {
  const bool autocast = bf16 && l.is_cpu() && l.scalar_type() == torch::kFloat32;
  MgfnOutput f;
  {
    const CpuBf16Autocast guard(autocast);
    f = feature_network->forward(normalise_vit(l), normalise_vit(r), normalise_cnn(l), normalise_cnn(r), timer);
  }
  if (!autocast) return f;
  const auto fp32 = [](torch::Tensor& t) { t = t.to(torch::kFloat32); };
  for (auto* level : {&f.left, &f.right, &f.context}) std::for_each(level->begin(), level->end(), fp32);
  fp32(f.stem2x);
  return f;
}

torch::Tensor MlgStereoImpl::upsample_final(const LgruState& state, const torch::Tensor& disparity,
                                           const torch::Tensor& stem2x, bool bf16) {
  // The upsampler's three convolutions at the half and full size are the costliest of the stage (fp32 at
  // 320x240: about 8 of its 12-15 ms); its BatchNorms, the mask's softmax and the weighted sum stay fp32.
  const CpuBf16Autocast guard(bf16 && disparity.is_cpu() && disparity.scalar_type() == torch::kFloat32);
  return recurrent_unit->upsample(state, disparity, stem2x);
}

MlgStereoOutput MlgStereoImpl::forward(const torch::Tensor& left, const torch::Tensor& right,
                                       const RunSettings& settings, StageTimer* timer) {
  validate_run_settings(settings);
  TORCH_CHECK(left.dim() == 4 && left.size(1) == 3 && left.sizes() == right.sizes(),
              "MLG-Stereo: expected two B x 3 x H x W images of one size, got ", left.sizes(), " and ", right.sizes());
  TORCH_CHECK(left.size(2) >= 64 && left.size(3) >= 64, "MLG-Stereo: images must be at least 64x64, got ",
              left.size(3), "x", left.size(2));
  const auto padding = Padding::to_multiple(left.size(2), left.size(3), 32);
  auto l = padding.pad(left), r = padding.pad(right);  // B x 3 x H x W, multiples of 32
  const auto bins = disparity_bins(settings.max_disparity, l.size(3));

  auto features = extract_features(l, r, settings.bf16_features, timer);
  auto volume = cost_volume->forward(features.left, features.right, bins, timer);
  auto state = recurrent_unit->prepare(features.context, volume.global_cost_volume);
  mark_stage(timer, "lgru_prepare");

  MlgStereoOutput out;
  out.max_disparity_used = 4 * bins;
  // B x 1 x H4 x W4, 1/4-scale pixels: d0, or where a warm start gives one, the previous result.
  auto disparity = warm_start_disparity(settings.initial_disparity, padding, volume.initial_disparity, bins);
  if (settings.training_outputs) {
    out.initial = padding.unpad(cost_volume->upsample_initial(disparity, features.left[0], features.stem2x));
  }
  if (settings.stop_after) settings.stop_after(0);
  for (int64_t k = 0; k < settings.iterations; ++k) {
    auto next = recurrent_unit->iterate(state, volume.combined, disparity);
    bool converged = false;
    if (settings.convergence_px > 0) {  // one synchronisation per iteration, only when asked for
      out.last_update_px = 4.0 * (next - disparity).abs().mean().item<double>();
      converged = out.last_update_px < settings.convergence_px;
    }
    disparity = next;
    if (settings.training_outputs) {
      out.iterations.push_back(padding.unpad(recurrent_unit->upsample(state, disparity, features.stem2x)));
    }
    mark_stage(timer, "lgru_iterations");
    out.iterations_used = k + 1;
    if (converged) break;
    if (settings.stop_after && k + 1 < settings.iterations && settings.stop_after(k + 1)) break;
  }
  out.disparity = settings.training_outputs
                      ? out.iterations.back()
                      : padding.unpad(upsample_final(state, disparity, features.stem2x, settings.bf16_features));
  if (!settings.training_outputs) {
    // At 1/4 scale against the initial distribution, then bilinear to the input grid.
    auto conf = disparity_confidence(volume.initial_probability, disparity);
    out.confidence = padding.unpad(torch::nn::functional::interpolate(
        conf, torch::nn::functional::InterpolateFuncOptions()
                  .size(std::vector<int64_t>{l.size(2), l.size(3)})
                  .mode(torch::kBilinear)
                  .align_corners(false)));
  }
  mark_stage(timer, "upsampling");
  return out;
}

}  // namespace mlg_stereo
