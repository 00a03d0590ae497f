// Surfaces of a procedural scene. Every surface is defined in the left view: a point with left coordinates
// (x, y) has disparity d(x, y) and appears at (x - d(x, y), y) in the right view. Disparity is quadratic
// around the surface centre, so fronto-parallel planes, slanted planes and curved patches share one exact
// closed-form inverse for the right view.
#pragma once

#include <array>
#include <vector>

#include <torch/torch.h>

#include "procedural_texture.hpp"
#include "scene_random.hpp"

namespace mlg_stereo {
namespace training_detail {

// d = d0 + b u + c v + e u^2 + f v^2 + g u v with u = x - xc, v = y - yc. Inside the surface's box
// (|u| <= ex, |v| <= ey) |dd/dx| <= the generator's horizontal slope bound < 1, so x -> x - d is increasing
// there and every right pixel sees at most one point of the surface.
struct DisparitySurface {
  double d0 = 0, b = 0, c = 0, e = 0, f = 0, g = 0;
  double xc = 0, yc = 0;
  double min = 0, max = 0;  // bounds of d over the box

  // x, y: broadcastable float tensors; returns their broadcast shape.
  torch::Tensor at(const torch::Tensor& x, const torch::Tensor& y) const;
  // Solves x - d(x, y) = x_r for the root where x - d is increasing. Returns {x, found}; found is false where
  // no such root exists (only outside the box, where the shape mask rejects the point anyway).
  std::array<torch::Tensor, 2> source_x(const torch::Tensor& x_r, const torch::Tensor& y) const;
};

enum class ShapeKind { Full, Ellipse, Polygon, Bar };

// A mask in left-view coordinates, so both views cut the surface along the same curve.
struct LayerShape {
  ShapeKind kind = ShapeKind::Full;
  double xc = 0, yc = 0;
  double angle = 0;
  double ra = 0, rb = 0;  // ellipse semi-axes; bar half-length and half-width
  std::vector<std::array<double, 2>> vertices;  // polygon, counter-clockwise around (xc, yc), star-shaped
  double hole_ra = 0, hole_rb = 0;              // elliptical hole at the centre when > 0
  double ex = 0, ey = 0;                        // half-extents of the axis-aligned bounding box

  torch::Tensor contains(const torch::Tensor& x, const torch::Tensor& y) const;  // bool, broadcast shape
};

struct SceneLayer {
  DisparitySurface surface;
  LayerShape shape;
  ProceduralTexture texture;
  double texture_dx = 0, texture_dy = 0;  // the texture scrolls by this over a fixed surface (moving views)
};

struct LayerLimits {
  int64_t height = 256, width = 512;
  double min_disparity = 0.5, max_disparity = 128;
  double max_horizontal_slope = 0.35, max_vertical_slope = 0.5;
  bool slanted = true, curved = true, thin = true;
  double slanted_probability = 0.5, curved_probability = 0.2, thin_probability = 0.15;
  TextureLimits texture;
  double far_background_probability = 0;
};

// The back plane covers every point either view can see; its disparity lies in the lower part of the range.
SceneLayer random_background(SceneRandom& rng, at::Generator& generator, const LayerLimits& limits,
                             const torch::Device& device);
// A ground plane below a random horizon: disparity at most the back plane's largest there (and at most
// mid-range), growing linearly towards the bottom row, where it is in front of the back plane: a road or floor
// seen by a level camera.
SceneLayer random_ground(SceneRandom& rng, at::Generator& generator, const LayerLimits& limits, double horizon_d,
                         const torch::Device& device);
// A foreground layer with disparity in [min_d0, max_disparity].
SceneLayer random_foreground(SceneRandom& rng, at::Generator& generator, const LayerLimits& limits, double min_d0,
                             const torch::Device& device);

}  // namespace training_detail
}  // namespace mlg_stereo
