#include "mlg_stereo/training/augmentation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "mlg_stereo/training/jpeg_artefacts.hpp"
#include "scene_random.hpp"

namespace mlg_stereo {
namespace {

namespace F = torch::nn::functional;
using training_detail::SceneRandom;

torch::Tensor resize(const torch::Tensor& chw, int64_t h, int64_t w, bool nearest) {
  auto opts = F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w});
  opts = nearest ? opts.mode(torch::kNearest) : opts.mode(torch::kBilinear).align_corners(false);
  return F::interpolate(chw.unsqueeze(0), opts).squeeze(0);
}

StereoSample rescale(const StereoSample& s, double sx, double sy) {
  const auto h = static_cast<int64_t>(std::lround(s.left.size(1) * sy));
  const auto w = static_cast<int64_t>(std::lround(s.left.size(2) * sx));
  StereoSample out;
  out.left = resize(s.left, h, w, false);
  out.right = resize(s.right, h, w, false);
  const auto real_sx = static_cast<double>(w) / static_cast<double>(s.left.size(2));
  const auto bilinear = resize(s.disparity, h, w, false) * real_sx;
  const auto nearest = resize(s.disparity, h, w, true) * real_sx;
  // A footprint straddling two surfaces (or a hole) mixes their values: keep only where the bilinear and
  // nearest values agree and every contributor was valid.
  const auto consistent = (bilinear - nearest).abs() <= 0.5;
  out.valid = ((resize(s.valid, h, w, false) >= 0.999) & consistent).to(torch::kFloat);
  out.disparity = bilinear;
  out.surface = s.surface.defined() ? resize(s.surface.to(torch::kFloat), h, w, true).to(torch::kLong) : s.surface;
  out.labelled = s.labelled;
  return out;
}

// Colour jitter factors for one view.
struct ColourDraw {
  double brightness = 1, contrast = 1, saturation = 1, hue = 0;
};

ColourDraw draw_colour(SceneRandom& rng, const AugmentationOptions& o) {
  ColourDraw d;
  d.brightness = rng.uniform(1.0 - o.brightness, 1.0 + o.brightness);
  d.contrast = rng.uniform(1.0 - o.contrast, 1.0 + o.contrast);
  d.saturation = rng.uniform(o.saturation_min, o.saturation_max);
  d.hue = rng.uniform(-o.hue, o.hue);
  return d;
}

torch::Tensor grey(const torch::Tensor& rgb) { return 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]; }

torch::Tensor apply_colour(torch::Tensor rgb, const ColourDraw& d) {
  rgb = rgb * d.brightness;
  const auto mean = grey(rgb).mean();
  rgb = (rgb - mean) * d.contrast + mean;
  const auto g = grey(rgb).unsqueeze(0);
  rgb = g + (rgb - g) * d.saturation;
  if (d.hue != 0.0) {
    // Hue as a rotation of the chroma plane in YIQ (hue is a fraction of the full turn, as in torchvision).
    const double a = 2.0 * M_PI * d.hue, c = std::cos(a), s = std::sin(a);
    const auto y = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2];
    const auto i = 0.596 * rgb[0] - 0.274 * rgb[1] - 0.322 * rgb[2];
    const auto q = 0.211 * rgb[0] - 0.523 * rgb[1] + 0.312 * rgb[2];
    const auto i2 = c * i - s * q, q2 = s * i + c * q;
    rgb = torch::stack({y + 0.956 * i2 + 0.621 * q2, y - 0.272 * i2 - 0.647 * q2, y - 1.106 * i2 + 1.703 * q2});
  }
  return rgb.clamp(0.0, 255.0);
}

void erase_rectangles(torch::Tensor& right, SceneRandom& rng) {
  const auto h = right.size(1), w = right.size(2);
  const auto mean = right.mean({1, 2}, /*keepdim=*/true);
  const auto count = rng.integer(1, 2);
  for (int64_t k = 0; k < count; ++k) {
    const auto dx = std::min<int64_t>(w, rng.integer(50, 100)), dy = std::min<int64_t>(h, rng.integer(50, 100));
    const auto x0 = rng.integer(0, w - dx), y0 = rng.integer(0, h - dy);
    right.slice(1, y0, y0 + dy).slice(2, x0, x0 + dx).copy_(mean.expand({3, dy, dx}));
  }
}

void validate(const StereoSample& s, const AugmentationOptions& o) {
  if (o.crop_height < 16 || o.crop_width < 16) throw std::invalid_argument("augmentation: crop must be >= 16x16");
  if (o.min_log2_scale > o.max_log2_scale || o.max_vertical_jitter < 0) {
    throw std::invalid_argument("augmentation: need min_log2_scale <= max_log2_scale and max_vertical_jitter >= 0");
  }
  if (o.jpeg_min_quality < 1 || o.jpeg_min_quality > o.jpeg_max_quality || o.jpeg_max_quality > 100) {
    throw std::invalid_argument("augmentation: need 1 <= jpeg_min_quality <= jpeg_max_quality <= 100");
  }
  if (!s.left.defined() || s.left.dim() != 3 || s.left.size(1) < 16 || s.left.size(2) < 16) {
    throw std::invalid_argument("augmentation: sample must be 3 x H x W with H, W >= 16");
  }
}

}  // namespace

StereoSample augment_sample(const StereoSample& sample, const AugmentationOptions& o, uint64_t seed) {
  validate(sample, o);
  SceneRandom rng(training_detail::mix64(seed ^ 0xA5A5F00Dull));
  const auto jitter = rng.chance(o.vertical_jitter_probability) ? rng.integer(-o.max_vertical_jitter, o.max_vertical_jitter) : 0;
  const auto margin = 2 * o.max_vertical_jitter;
  const double h0 = static_cast<double>(sample.left.size(1)), w0 = static_cast<double>(sample.left.size(2));
  // The smallest scale that still covers the crop (plus the jitter margin), with a pixel to spare.
  const double min_sy = (o.crop_height + margin + 1) / h0, min_sx = (o.crop_width + 1) / w0;
  double sx = 1.0, sy = 1.0;
  if (o.spatial) {
    sx = sy = std::pow(2.0, rng.uniform(o.min_log2_scale, o.max_log2_scale));
    if (rng.chance(o.stretch_probability)) {
      sx *= std::pow(2.0, rng.uniform(-o.max_log2_stretch, o.max_log2_stretch));
      sy *= std::pow(2.0, rng.uniform(-o.max_log2_stretch, o.max_log2_stretch));
    }
  }
  sx = std::max(sx, min_sx);
  sy = std::max(sy, min_sy);
  const bool unscaled = std::abs(sx - 1.0) < 1e-9 && std::abs(sy - 1.0) < 1e-9;
  StereoSample s = unscaled ? sample : rescale(sample, sx, sy);

  const auto h = s.left.size(1), w = s.left.size(2);
  const auto y0 = rng.integer(o.max_vertical_jitter, h - o.crop_height - o.max_vertical_jitter);
  const auto x0 = rng.integer(0, w - o.crop_width);
  auto crop = [&](const torch::Tensor& t, int64_t dy) {
    return t.defined() ? t.slice(1, y0 + dy, y0 + dy + o.crop_height).slice(2, x0, x0 + o.crop_width).clone() : t;
  };
  StereoSample out{crop(s.left, 0), crop(s.right, jitter), crop(s.disparity, 0), crop(s.valid, 0), crop(s.surface, 0)};
  out.labelled = s.labelled;

  if (o.colour) {
    const auto a = draw_colour(rng, o);
    const auto b = rng.chance(o.asymmetric_probability) ? draw_colour(rng, o) : a;
    out.left = apply_colour(out.left, a);
    out.right = apply_colour(out.right, b);
  }
  if (rng.chance(o.eraser_probability)) erase_rectangles(out.right, rng);
  if (o.jpeg_probability > 0 && rng.chance(o.jpeg_probability)) {
    const auto quality = static_cast<int>(rng.integer(o.jpeg_min_quality, o.jpeg_max_quality));
    out.left = jpeg_round_trip(out.left, quality);
    out.right = jpeg_round_trip(out.right, quality);
  }
  return out;
}

AugmentationOptions photometric_augmentation(AugmentationOptions o) {
  o.vertical_jitter_probability = 0;
  o.eraser_probability = 0;
  o.asymmetric_probability = 0;
  o.jpeg_probability = 0;
  return o;
}

}  // namespace mlg_stereo
