#include "scene_layers.hpp"

#include <algorithm>
#include <cmath>

namespace mlg_stereo {
namespace training_detail {
namespace {

constexpr double kPi = 3.14159265358979323846;

enum class SurfaceKind { Fronto, Slanted, Curved };

double horizontal_slope(const DisparitySurface& s, double ex, double ey) {
  return std::abs(s.b) + 2.0 * std::abs(s.e) * ex + std::abs(s.g) * ey;
}

// A surface with dd/dx = s appears (1 - s) times narrower in the right view, so its texture's band limit is
// widened by 1 / (1 - s) to hold in both views.
TextureLimits texture_limits_for(const DisparitySurface& surface, const LayerShape& shape, const LayerLimits& limits) {
  const double stretch = 1.0 / (1.0 - std::min(horizontal_slope(surface, shape.ex, shape.ey), 0.9));
  TextureLimits t = limits.texture;
  t.min_wavelength *= stretch;
  t.min_edge_width *= stretch;
  return t;
}

// Fits the surface to the generator's limits over its box: first the horizontal slope (invertibility and a
// bounded stretch between the views), then the disparity range.
void constrain_surface(DisparitySurface& s, double ex, double ey, const LayerLimits& limits) {
  const double slope = horizontal_slope(s, ex, ey);
  if (slope > limits.max_horizontal_slope) {
    const double k = limits.max_horizontal_slope / slope;
    s.b *= k;
    s.e *= k;
    s.g *= k;
  }
  double spread = std::abs(s.b) * ex + std::abs(s.c) * ey + std::abs(s.e) * ex * ex + std::abs(s.f) * ey * ey +
                  std::abs(s.g) * ex * ey;
  const double half_range = 0.5 * (limits.max_disparity - limits.min_disparity);
  if (spread > half_range) {
    const double k = half_range / spread;
    for (double* p : {&s.b, &s.c, &s.e, &s.f, &s.g}) *p *= k;
    spread = half_range;
  }
  s.d0 = std::clamp(s.d0, limits.min_disparity + spread, limits.max_disparity - spread);
  s.min = s.d0 - spread;
  s.max = s.d0 + spread;
}

DisparitySurface random_surface(SceneRandom& rng, SurfaceKind kind, double d0, const LayerShape& shape,
                                const LayerLimits& limits) {
  DisparitySurface s;
  s.xc = shape.xc;
  s.yc = shape.yc;
  s.d0 = d0;
  if (kind != SurfaceKind::Fronto) {
    s.b = rng.symmetric(limits.max_horizontal_slope);
    s.c = rng.symmetric(limits.max_vertical_slope);
  }
  if (kind == SurfaceKind::Curved) {
    // Bulge at the box edge: a few px up to a quarter of the mean disparity, either sign.
    const double depth = rng.uniform(2.0, 4.0 + 0.25 * d0);
    s.e = rng.symmetric(depth) / (shape.ex * shape.ex);
    s.f = rng.symmetric(depth) / (shape.ey * shape.ey);
    s.g = rng.symmetric(0.5 * depth) / (shape.ex * shape.ey);
  }
  constrain_surface(s, shape.ex, shape.ey, limits);
  return s;
}

// Axis-aligned half-extents of a rotated ellipse (semi-axes a, b) or rectangle (half-sides a, b).
std::array<double, 2> rotated_extent(ShapeKind kind, double a, double b, double angle) {
  const double c = std::abs(std::cos(angle));
  const double s = std::abs(std::sin(angle));
  if (kind == ShapeKind::Bar) return {a * c + b * s, a * s + b * c};
  return {std::hypot(a * c, b * s), std::hypot(a * s, b * c)};
}

// n vertices at evenly spaced angles with jitter < 0.2 of a step: consecutive angles stay ordered and every
// wedge is narrower than pi, which the wedge-and-edge inside test relies on.
std::vector<std::array<double, 2>> random_polygon(SceneRandom& rng, double size) {
  const int64_t n = rng.integer(3, 9);
  const double start = rng.uniform(0.0, 2.0 * kPi);
  std::vector<std::array<double, 2>> vertices;
  for (int64_t i = 0; i < n; ++i) {
    const double theta = start + 2.0 * kPi * (static_cast<double>(i) + rng.symmetric(0.2)) / static_cast<double>(n);
    const double r = size * rng.uniform(0.45, 1.0);
    vertices.push_back({r * std::cos(theta), r * std::sin(theta)});
  }
  return vertices;
}

void finish_extent(LayerShape& s) {
  if (s.kind == ShapeKind::Polygon) {
    for (const auto& p : s.vertices) {
      s.ex = std::max(s.ex, std::abs(p[0]));
      s.ey = std::max(s.ey, std::abs(p[1]));
    }
  } else {
    const auto e = rotated_extent(s.kind, s.ra, s.rb, s.angle);
    s.ex = e[0];
    s.ey = e[1];
  }
  s.ex += 1.0;  // margin so that pixel rounding never clips the shape
  s.ey += 1.0;
}

void draw_thin_bar(LayerShape& s, SceneRandom& rng, const LayerLimits& limits) {
  s.kind = ShapeKind::Bar;
  s.ra = rng.uniform(0.2, 0.8) * static_cast<double>(limits.height);
  s.rb = rng.uniform(0.6, 3.0);
  // Near-vertical poles are the hard case for stereo (thin in the matching direction).
  if (rng.chance(0.6)) s.angle = 0.5 * kPi + rng.symmetric(0.25);
}

void draw_solid(LayerShape& s, SceneRandom& rng, const LayerLimits& limits) {
  const double size = rng.log_uniform(0.03, 0.35) * 0.5 * static_cast<double>(limits.width + limits.height);
  const double r = rng.uniform();
  if (r < 0.4) {
    s.kind = ShapeKind::Ellipse;
    s.ra = size;
    s.rb = size * rng.uniform(0.35, 1.0);
  } else if (r < 0.85) {
    s.kind = ShapeKind::Polygon;
    s.vertices = random_polygon(rng, size);
  } else {
    s.kind = ShapeKind::Bar;
    s.ra = size * rng.uniform(0.6, 1.5);
    s.rb = rng.uniform(3.0, std::max(4.0, 0.25 * size));
  }
  // Holes let the background show through an object: occlusions on both sides of a thin frame.
  if (s.kind != ShapeKind::Bar && rng.chance(0.15)) {
    s.hole_ra = size * rng.uniform(0.15, 0.4);
    s.hole_rb = s.hole_ra * rng.uniform(0.5, 1.0);
  }
}

LayerShape random_shape(SceneRandom& rng, const LayerLimits& limits, bool thin) {
  LayerShape s;
  const auto w = static_cast<double>(limits.width);
  const auto h = static_cast<double>(limits.height);
  s.xc = rng.uniform(-0.1 * w, 1.1 * w);
  s.yc = rng.uniform(-0.1 * h, 1.1 * h);
  s.angle = rng.uniform(0.0, 2.0 * kPi);
  if (thin) {
    draw_thin_bar(s, rng, limits);
  } else {
    draw_solid(s, rng, limits);
  }
  finish_extent(s);
  return s;
}

torch::Tensor inside_ellipse(const torch::Tensor& qx, const torch::Tensor& qy, double angle, double a, double b) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  const auto along = (qx * c + qy * s) / a;
  const auto across = (qy * c - qx * s) / b;
  return along * along + across * across <= 1.0;
}

// Union of the triangles (centre, p_i, p_i+1): a point is in triangle i when it lies in the wedge between the
// two rays and on the centre's side of the edge.
torch::Tensor inside_polygon(const torch::Tensor& qx, const torch::Tensor& qy,
                             const std::vector<std::array<double, 2>>& vertices) {
  torch::Tensor inside;
  for (size_t i = 0; i < vertices.size(); ++i) {
    const auto& p = vertices[i];
    const auto& q = vertices[(i + 1) % vertices.size()];
    const auto wedge = ((qy * p[0] - qx * p[1]) >= 0.0) & ((qx * q[1] - qy * q[0]) >= 0.0);
    const auto edge = ((qy - p[1]) * (q[0] - p[0]) - (qx - p[0]) * (q[1] - p[1])) >= 0.0;
    const auto triangle = wedge & edge;
    inside = inside.defined() ? inside | triangle : triangle;
  }
  return inside;
}

}  // namespace

torch::Tensor DisparitySurface::at(const torch::Tensor& x, const torch::Tensor& y) const {
  const auto u = x - xc;
  const auto v = y - yc;
  auto d = u * b + v * c + d0;
  if (e != 0.0 || f != 0.0 || g != 0.0) d = d + u * u * e + v * v * f + u * v * g;
  return d;
}

std::array<torch::Tensor, 2> DisparitySurface::source_x(const torch::Tensor& x_r, const torch::Tensor& y) const {
  // x - d(x, y) - x_r = A u^2 + B u + C in u = x - xc.
  const auto v = y - yc;
  const double a = -e;
  const auto b_term = (1.0 - b) - v * g;
  const auto c_term = (xc - d0) - x_r - v * c - v * v * f;
  if (a == 0.0) {  // plane: linear, exact
    const auto u = -c_term / b_term;
    return {u + xc, (b_term + torch::zeros_like(u)) > 1e-6};
  }
  // Increasing root, in the cancellation-free form u = -2C / (B + sqrt(B^2 - 4AC)).
  const auto disc = b_term * b_term - (4.0 * a) * c_term;
  const auto denom = b_term + disc.clamp_min(0.0).sqrt();
  const auto u = -2.0 * c_term / denom;
  return {u + xc, (disc >= 0.0) & (denom > 1e-6)};
}

torch::Tensor LayerShape::contains(const torch::Tensor& x, const torch::Tensor& y) const {
  const auto qx = x - xc;
  const auto qy = y - yc;
  torch::Tensor inside;
  switch (kind) {
    case ShapeKind::Full:
      return torch::ones_like(qx + qy, torch::kBool);
    case ShapeKind::Ellipse:
      inside = inside_ellipse(qx, qy, angle, ra, rb);
      break;
    case ShapeKind::Polygon:
      inside = inside_polygon(qx, qy, vertices);
      break;
    case ShapeKind::Bar: {
      const double c = std::cos(angle);
      const double s = std::sin(angle);
      inside = ((qx * c + qy * s).abs() <= ra) & ((qy * c - qx * s).abs() <= rb);
      break;
    }
  }
  if (hole_ra > 0.0) inside = inside & inside_ellipse(qx, qy, angle, hole_ra, hole_rb).logical_not();
  return inside;
}

SceneLayer random_background(SceneRandom& rng, at::Generator& generator, const LayerLimits& limits,
                             const torch::Device& device) {
  SceneLayer layer;
  // Every point a view can see: left x in [0, W-1], right-view sources up to W-1+max_disparity.
  auto& shape = layer.shape;
  shape.kind = ShapeKind::Full;
  shape.xc = 0.5 * (static_cast<double>(limits.width - 1) + limits.max_disparity);
  shape.yc = 0.5 * static_cast<double>(limits.height - 1);
  shape.ex = shape.xc + 1.0;
  shape.ey = shape.yc + 1.0;
  SurfaceKind kind = SurfaceKind::Fronto;
  if (limits.curved && rng.chance(0.5 * limits.curved_probability)) {
    kind = SurfaceKind::Curved;
  } else if (limits.slanted && rng.chance(limits.slanted_probability)) {
    kind = SurfaceKind::Slanted;
  }
  const double range = limits.max_disparity - limits.min_disparity;
  const bool far = limits.far_background_probability > 0.0 && rng.chance(limits.far_background_probability);
  const double d0 = limits.min_disparity + rng.uniform(0.0, far ? 0.03 : 0.3) * range;
  layer.surface = random_surface(rng, kind, d0, shape, limits);
  layer.texture =
      random_texture(rng, generator, texture_limits_for(layer.surface, layer.shape, limits), device);
  return layer;
}

SceneLayer random_ground(SceneRandom& rng, at::Generator& generator, const LayerLimits& limits, double horizon_d,
                         const torch::Device& device) {
  SceneLayer layer;
  const auto w = static_cast<double>(limits.width);
  const auto h = static_cast<double>(limits.height);
  const double horizon = rng.uniform(0.15, 0.7) * h;
  // Starts at the back plane's far end (at most mid-range, so that it always rises) and ends in front of it.
  const double start_d = std::min(horizon_d, 0.5 * limits.max_disparity);
  const double bottom_d = std::max(start_d + rng.uniform(0.3, 1.0) * (limits.max_disparity - start_d),
                                   std::min(limits.max_disparity, horizon_d + 1.0));
  auto& shape = layer.shape;
  // A slightly rolled band from the horizon to below the last row, wide enough for every right-view source.
  shape.kind = ShapeKind::Bar;
  shape.angle = rng.symmetric(0.03);
  shape.xc = 0.5 * (w - 1.0 + limits.max_disparity);
  shape.ra = shape.xc + 2.0;
  // Deep enough that the roll never lifts the band's lower edge into the image at either end.
  shape.rb = 0.5 * (h - horizon) + shape.ra * std::abs(std::sin(shape.angle)) + 4.0;
  shape.yc = horizon + shape.rb;
  finish_extent(shape);
  DisparitySurface& s = layer.surface;
  s.xc = shape.xc;
  s.yc = shape.yc;
  s.c = (bottom_d - start_d) / std::max(1.0, h - horizon);
  s.b = rng.symmetric(0.02);
  s.d0 = start_d + s.c * (shape.yc - horizon);
  constrain_surface(s, shape.ex, shape.ey, limits);
  layer.texture = random_texture(rng, generator, texture_limits_for(layer.surface, layer.shape, limits), device);
  return layer;
}

SceneLayer random_foreground(SceneRandom& rng, at::Generator& generator, const LayerLimits& limits, double min_d0,
                             const torch::Device& device) {
  SceneLayer layer;
  const bool thin = limits.thin && rng.chance(limits.thin_probability);
  layer.shape = random_shape(rng, limits, thin);
  SurfaceKind kind = SurfaceKind::Fronto;
  if (!thin && limits.curved && rng.chance(limits.curved_probability)) {
    kind = SurfaceKind::Curved;
  } else if (limits.slanted && rng.chance(limits.slanted_probability)) {
    kind = SurfaceKind::Slanted;
  }
  // Skewed towards the far end: near objects are large in disparity but should not dominate every scene.
  const double lo = std::min(min_d0, limits.max_disparity);
  const double d0 = lo + (limits.max_disparity - lo) * std::pow(rng.uniform(), 1.5);
  layer.surface = random_surface(rng, kind, d0, layer.shape, limits);
  layer.texture =
      random_texture(rng, generator, texture_limits_for(layer.surface, layer.shape, limits), device);
  return layer;
}

}  // namespace training_detail
}  // namespace mlg_stereo
