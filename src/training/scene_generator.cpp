#include "mlg_stereo/training/scene_generator.hpp"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "scene_layers.hpp"

namespace mlg_stereo {
namespace {

namespace F = torch::nn::functional;
using training_detail::SceneLayer;
using training_detail::SceneRandom;

void require(bool condition, const std::string& what) {
  if (!condition) throw std::invalid_argument("SceneGeneratorOptions: " + what);
}

void validate(const SceneGeneratorOptions& o) {
  require(o.height >= 8 && o.width >= 8, "height and width must be >= 8");
  require(o.min_disparity > 0.0 && o.max_disparity > o.min_disparity, "need 0 < min_disparity < max_disparity");
  require(o.min_layers >= 0 && o.max_layers >= o.min_layers, "need 0 <= min_layers <= max_layers");
  require(o.max_horizontal_slope >= 0.0 && o.max_horizontal_slope <= 0.9, "max_horizontal_slope must be in [0, 0.9]");
  require(o.max_vertical_slope >= 0.0, "max_vertical_slope must be >= 0");
  require(o.min_texture_wavelength >= 2.0, "min_texture_wavelength must be >= 2 px (sampling limit)");
  require(o.min_edge_width > 0.0, "min_edge_width must be > 0");
  require(o.gain_min > 0.0 && o.gain_max >= o.gain_min, "need 0 < gain_min <= gain_max");
  require(o.gamma_min > 0.0 && o.gamma_max >= o.gamma_min, "need 0 < gamma_min <= gamma_max");
  require(o.noise_sigma_max >= 0.0 && o.blur_sigma_max >= 0.0, "noise and blur sigmas must be >= 0");
  require(o.occlusion_tolerance >= 0.0, "occlusion_tolerance must be >= 0");
  for (const double p : {o.photo_probability, o.ground_probability, o.far_background_probability,
                         o.range_variation_probability, o.low_light_probability, o.grey_probability})
    require(p >= 0.0 && p <= 1.0, "probabilities must be in [0, 1]");
  if (o.photos) {
    for (const auto& image : o.photos->images)
      require(image.dim() == 3 && image.size(0) == 3 && image.size(1) >= 16 && image.size(2) >= 16 &&
                  image.scalar_type() == torch::kByte,
              "texture bank images must be [3, H >= 16, W >= 16] uint8");
  }
}

training_detail::LayerLimits layer_limits(const SceneGeneratorOptions& o) {
  training_detail::LayerLimits l;
  l.height = o.height;
  l.width = o.width;
  l.min_disparity = o.min_disparity;
  l.max_disparity = o.max_disparity;
  l.max_horizontal_slope = o.max_horizontal_slope;
  l.max_vertical_slope = o.max_vertical_slope;
  l.slanted = o.slanted;
  l.curved = o.curved;
  l.thin = o.thin_structures;
  l.slanted_probability = o.slanted_probability;
  l.curved_probability = o.curved_probability;
  l.thin_probability = o.thin_probability;
  l.texture.min_wavelength = o.min_texture_wavelength;
  l.texture.min_edge_width = o.min_edge_width;
  l.texture.flat_probability = o.textureless_probability;
  l.texture.photos = o.photos.get();
  l.texture.photo_probability = o.photo_probability;
  l.far_background_probability = o.far_background_probability;
  return l;
}

// Pixel rectangle [x0, x1] x [y0, y1] (inclusive) that a layer can cover in one view.
struct Box {
  int64_t x0 = 0, x1 = -1, y0 = 0, y1 = -1;
  bool empty() const { return x1 < x0 || y1 < y0; }
  int64_t width() const { return x1 - x0 + 1; }
  int64_t height() const { return y1 - y0 + 1; }
};

int64_t floor_clamped(double v, int64_t hi) {
  return std::clamp<int64_t>(static_cast<int64_t>(std::floor(std::clamp(v, -1e9, 1e9))), 0, hi);
}

// In the right view the shape's box moves left by the layer's disparity, between its min and max.
Box layer_box(const SceneLayer& layer, bool right_view, int64_t height, int64_t width) {
  const auto& s = layer.shape;
  double lo = s.xc - s.ex;
  double hi = s.xc + s.ex;
  if (right_view) {
    lo -= layer.surface.max;
    hi -= layer.surface.min;
  }
  Box box;
  if (hi < 0.0 || lo > static_cast<double>(width - 1)) return box;
  if (s.yc + s.ey < 0.0 || s.yc - s.ey > static_cast<double>(height - 1)) return box;
  box.x0 = floor_clamped(lo, width - 1);
  box.x1 = floor_clamped(std::ceil(hi), width - 1);
  box.y0 = floor_clamped(s.yc - s.ey, height - 1);
  box.y1 = floor_clamped(std::ceil(s.yc + s.ey), height - 1);
  return box;
}

struct RenderedView {
  torch::Tensor colour;     // [3, H, W]
  torch::Tensor disparity;  // [H, W], -inf where nothing was drawn (never: the back plane covers all)
  torch::Tensor label;      // [H, W] int64, index of the front-most layer
};

// Draws one layer into the z-buffer of a view, restricted to the layer's box.
void draw_layer(RenderedView& view, const SceneLayer& layer, int64_t index, bool right_view,
                const torch::TensorOptions& options) {
  const Box box = layer_box(layer, right_view, view.disparity.size(0), view.disparity.size(1));
  if (box.empty()) return;
  const auto x = torch::arange(box.x0, box.x1 + 1, options).view({1, box.width()});
  const auto y = torch::arange(box.y0, box.y1 + 1, options).view({box.height(), 1});
  torch::Tensor source = x.expand({box.height(), box.width()});  // left-view x of the surface point, [h, w]
  torch::Tensor found;
  if (right_view) {
    const auto solved = layer.surface.source_x(x, y);
    source = solved[0];
    found = solved[1];
  }
  const auto d = layer.surface.at(source, y);  // [h, w]
  auto depth = view.disparity.narrow(0, box.y0, box.height()).narrow(1, box.x0, box.width());
  auto wins = layer.shape.contains(source, y) & (d > depth);
  if (found.defined()) wins = wins & found;
  if (!wins.any().item<bool>()) return;
  const auto colour = training_detail::evaluate_texture(layer.texture, source - layer.shape.xc - layer.texture_dx,
                                                        y - layer.shape.yc - layer.texture_dy);  // [3, h, w]
  auto target = view.colour.narrow(1, box.y0, box.height()).narrow(2, box.x0, box.width());
  target.copy_(torch::where(wins.unsqueeze(0), colour, target));
  depth.copy_(torch::where(wins, d, depth));
  view.label.narrow(0, box.y0, box.height()).narrow(1, box.x0, box.width()).masked_fill_(wins, index);
}

RenderedView render_view(const std::vector<SceneLayer>& layers, int64_t height, int64_t width, bool right_view,
                         const torch::TensorOptions& options) {
  RenderedView view;
  view.colour = torch::zeros({3, height, width}, options);
  view.disparity = torch::full({height, width}, -std::numeric_limits<float>::infinity(), options);
  view.label = torch::full({height, width}, -1, options.dtype(torch::kLong));
  for (size_t i = 0; i < layers.size(); ++i) draw_layer(view, layers[i], static_cast<int64_t>(i), right_view, options);
  return view;
}

// [H, W] bool: the left pixel's surface point lands inside the right image and no other surface covers that
// exact (sub-pixel) right-view point with a larger disparity. Evaluated analytically, not from the rendered
// right view, so the mask has no resampling error.
torch::Tensor visible_in_right(const std::vector<SceneLayer>& layers, const RenderedView& left, double tolerance,
                               const torch::TensorOptions& options) {
  const int64_t height = left.disparity.size(0);
  const int64_t width = left.disparity.size(1);
  const auto x = torch::arange(0, width, options).view({1, width});
  const auto x_right = x - left.disparity;  // [H, W]
  auto valid = (x_right >= 0.0) & (x_right <= static_cast<double>(width - 1));
  for (size_t i = 0; i < layers.size(); ++i) {
    const auto& layer = layers[i];
    // The right-view box: a layer outside the left image can still cover points of the right view.
    const Box rows = layer_box(layer, true, height, width);
    if (rows.empty()) continue;
    const int64_t h = rows.height();
    const auto y = torch::arange(rows.y0, rows.y1 + 1, options).view({h, 1});
    const auto solved = layer.surface.source_x(x_right.narrow(0, rows.y0, h), y);
    const auto covers = solved[1] & layer.shape.contains(solved[0], y) &
                        (left.label.narrow(0, rows.y0, h) != static_cast<int64_t>(i));
    const auto in_front = covers & (layer.surface.at(solved[0], y) > left.disparity.narrow(0, rows.y0, h) + tolerance);
    valid.narrow(0, rows.y0, h).logical_and_(in_front.logical_not());
  }
  return valid;
}

// Separable Gaussian, replicate padding. image: [3, H, W].
torch::Tensor gaussian_blur(const torch::Tensor& image, double sigma) {
  const auto radius = static_cast<int64_t>(std::ceil(3.0 * sigma));
  const auto k = torch::arange(-radius, radius + 1, image.options());
  auto kernel = torch::exp(-(k * k) / (2.0 * sigma * sigma));
  kernel = kernel / kernel.sum();
  const auto horizontal = kernel.view({1, 1, 1, -1}).expand({3, 1, 1, 2 * radius + 1});
  const auto vertical = kernel.view({1, 1, -1, 1}).expand({3, 1, 2 * radius + 1, 1});
  auto out = F::pad(image.unsqueeze(0), F::PadFuncOptions({radius, radius, radius, radius}).mode(torch::kReplicate));
  out = F::conv2d(out, horizontal.contiguous(), F::Conv2dFuncOptions().groups(3));
  out = F::conv2d(out, vertical.contiguous(), F::Conv2dFuncOptions().groups(3));
  return out.squeeze(0);
}

// Camera response of one view: gamma, gain with colour balance, optional blur, sensor noise. [3, H, W].
// `darkness` (<= 1) scales the light of both views alike; dark scenes get the stronger noise of a high gain.
torch::Tensor apply_photometric(const torch::Tensor& image, SceneRandom& rng, at::Generator& generator,
                                const SceneGeneratorOptions& o, double darkness) {
  const double gamma = rng.uniform(o.gamma_min, o.gamma_max);
  const double gain = rng.uniform(o.gain_min, o.gain_max);
  std::vector<double> gains(3);
  for (auto& g : gains) g = gain * (1.0 + rng.symmetric(o.colour_balance));
  const bool blur = o.blur_sigma_max > 0.0 && rng.chance(o.blur_probability);
  const double blur_sigma = rng.uniform(0.25, 1.0) * o.blur_sigma_max;
  const double noise_sigma = rng.uniform(0.0, o.noise_sigma_max) * (darkness < 1.0 ? 2.5 : 1.0);

  const auto gain_column = torch::tensor(gains, image.options()).view({3, 1, 1});
  auto out = (image / 255.0).clamp_min(0.0).pow(gamma) * (255.0 * darkness) * gain_column;
  if (blur) out = gaussian_blur(out, blur_sigma);
  if (noise_sigma > 0.0) {
    // Drawn on the CPU generator for determinism, then moved to the target device.
    out = out + torch::randn(out.sizes(), generator, torch::kFloat).to(out.device()) * noise_sigma;
  }
  return out.clamp_(0.0, 255.0);
}

}  // namespace

SceneGeneratorOptions realistic_scene_options(SceneGeneratorOptions o) {
  o.photo_probability = 0.7;
  o.ground_probability = 0.35;
  o.far_background_probability = 0.3;
  o.range_variation_probability = 0.5;
  o.low_light_probability = 0.12;
  o.grey_probability = 0.2;
  o.min_layers = 4;
  o.max_layers = 16;
  o.thin_probability = 0.2;
  return o;
}

SceneGenerator::SceneGenerator(SceneGeneratorOptions options, uint64_t seed) : options_(options), seed_(seed) {
  validate(options_);
}

StereoSample SceneGenerator::next() { return sample(next_index_++); }

StereoSample SceneGenerator::sample(uint64_t index) const { return sample_in_motion(index, 0, CameraMotion()); }

namespace {

// Frame `frame` of a sideways camera motion: foreground layers move as a whole, the back plane and ground
// (the first `backgrounds` layers, which must keep covering the view) scroll their texture.
void move_layers(std::vector<SceneLayer>& layers, size_t backgrounds, int64_t frame, const CameraMotion& motion) {
  const auto t = static_cast<double>(frame);
  for (size_t i = 0; i < layers.size(); ++i) {
    auto& layer = layers[i];
    const double dx = t * (motion.pan_px + motion.lateral * layer.surface.d0);
    const double dy = t * motion.pan_y_px;
    if (i < backgrounds) {
      layer.texture_dx += dx;
      layer.texture_dy += dy;
      continue;
    }
    layer.surface.xc += dx;
    layer.surface.yc += dy;
    layer.shape.xc += dx;
    layer.shape.yc += dy;
  }
}

}  // namespace

StereoSample SceneGenerator::sample_in_motion(uint64_t index, int64_t frame, const CameraMotion& motion) const {
  torch::NoGradGuard no_grad;
  SceneRandom rng(training_detail::mix64(seed_ ^ training_detail::mix64(index + 0x632BE59BD9B4E019ull)));
  auto generator = at::detail::createCPUGenerator(rng.next_u64());
  auto limits = layer_limits(options_);
  const auto& device = options_.device;
  // Each draw below happens only when its feature is on, so classic scenes keep their random sequence.
  if (options_.range_variation_probability > 0.0 && rng.chance(options_.range_variation_probability)) {
    const double range = options_.max_disparity - options_.min_disparity;
    limits.max_disparity = options_.min_disparity + range * rng.log_uniform(0.15, 1.0);
  }

  std::vector<SceneLayer> layers;
  layers.push_back(training_detail::random_background(rng, generator, limits, device));
  if (options_.ground_probability > 0.0 && rng.chance(options_.ground_probability))
    layers.push_back(training_detail::random_ground(rng, generator, limits, layers[0].surface.max, device));
  const size_t backgrounds = layers.size();
  const int64_t count = rng.integer(options_.min_layers, options_.max_layers);
  for (int64_t i = 0; i < count; ++i)
    layers.push_back(training_detail::random_foreground(rng, generator, limits, layers[0].surface.d0, device));
  if (frame != 0) {
    move_layers(layers, backgrounds, frame, motion);
    // Sensor noise of its own for each frame; everything else about the cameras stays.
    // (Not drawn from rng: the photometric draws below must be those of frame 0.)
    generator = at::detail::createCPUGenerator(
        training_detail::mix64(seed_ ^ training_detail::mix64(index ^ training_detail::mix64(static_cast<uint64_t>(frame)))));
  }

  const auto options = torch::TensorOptions().dtype(torch::kFloat).device(device);
  const auto left = render_view(layers, options_.height, options_.width, false, options);
  const auto right = render_view(layers, options_.height, options_.width, true, options);

  StereoSample sample;
  sample.left = left.colour;
  sample.right = right.colour;
  if (options_.photometric) {
    const bool dark = options_.low_light_probability > 0.0 && rng.chance(options_.low_light_probability);
    const double darkness = dark ? rng.uniform(0.1, 0.35) : 1.0;
    sample.left = apply_photometric(sample.left, rng, generator, options_, darkness);
    sample.right = apply_photometric(sample.right, rng, generator, options_, darkness);
  }
  if (options_.grey_probability > 0.0 && rng.chance(options_.grey_probability)) {
    // Rec. 601 luma, the same for both views.
    const auto weights = torch::tensor({0.299, 0.587, 0.114}, sample.left.options()).view({3, 1, 1});
    sample.left = (sample.left * weights).sum(0, true).expand({3, -1, -1}).contiguous();
    sample.right = (sample.right * weights).sum(0, true).expand({3, -1, -1}).contiguous();
  }
  sample.disparity = left.disparity.unsqueeze(0);
  sample.surface = left.label.unsqueeze(0);
  sample.valid = visible_in_right(layers, left, options_.occlusion_tolerance, options).unsqueeze(0).to(torch::kFloat);
  return sample;
}

}  // namespace mlg_stereo
