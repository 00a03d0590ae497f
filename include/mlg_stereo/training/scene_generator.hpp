// Procedural stereo scenes with exact ground truth, for training MLG-Stereo on data the project makes itself.
// libtorch only (no OpenCV), so it runs on a GPU machine that has nothing else.
//
// A scene is a back plane plus K layers (fronto-parallel planes, slanted planes, curved patches, thin bars),
// each with a procedural texture and a shape mask. Every surface is defined in left-view coordinates: its
// point (x, y) has disparity d(x, y) and appears at x - d(x, y) in the right view. Both views are rendered by
// z-buffer (largest disparity wins); the right view inverts x -> x - d(x, y) in closed form per surface and
// evaluates texture and mask at the exact sub-pixel source point, so the two views agree to sub-pixel
// precision before the photometric changes are applied.
#pragma once

#include <cstdint>
#include <memory>

#include <torch/torch.h>

#include "mlg_stereo/training/texture_bank.hpp"

namespace mlg_stereo {

struct SceneGeneratorOptions {
  int64_t height = 256;
  int64_t width = 512;
  double min_disparity = 0.5;  // px, > 0
  double max_disparity = 128;  // px, every ground-truth value lies in [min_disparity, max_disparity]
  int min_layers = 3;          // foreground layers in front of the back plane
  int max_layers = 10;

  bool slanted = true;  // slanted planes d = a + b x + c y
  double slanted_probability = 0.5;
  bool curved = true;  // quadratic patches
  double curved_probability = 0.2;
  bool thin_structures = true;  // bars and poles 1-6 px wide
  double thin_probability = 0.15;
  // |dd/dx| bound: keeps x -> x - d invertible per surface and limits the stretch between the views to
  // [1 - s, 1 + s], so the finest texture stays above the sampling limit in the right view too.
  double max_horizontal_slope = 0.35;
  double max_vertical_slope = 0.5;  // |dd/dy|: a ground plane changes disparity mostly along y

  double min_texture_wavelength = 4.5;  // px, finest texture detail (band limit against aliasing)
  double min_edge_width = 2.0;          // px, sharpest texture edge (10-90 %)
  double textureless_probability = 0.1;

  // Differences between the views, drawn independently for each view. Off: right is an exact re-rendering.
  bool photometric = true;
  double gain_min = 0.8, gain_max = 1.2;
  double colour_balance = 0.05;  // per-channel gain deviation
  double gamma_min = 0.8, gamma_max = 1.25;
  double noise_sigma_max = 3.0;  // grey levels, uniform in [0, max]
  double blur_probability = 0.3;
  double blur_sigma_max = 0.8;  // px, Gaussian

  // Closer to real scenes (all off by default, so the classic scenes stay as they were;
  // realistic_scene_options() turns them on).
  std::shared_ptr<const TextureBank> photos;  // photographs as textures, with photo_probability per surface
  double photo_probability = 0;
  double ground_probability = 0;           // a ground plane whose disparity grows towards the bottom row
  double far_background_probability = 0;   // back plane within 3 % of the range above min_disparity (sky)
  double range_variation_probability = 0;  // the scene's largest disparity log-uniform in [0.15, 1] x max
  double low_light_probability = 0;        // both views 3-10x darker with strong sensor noise
  double grey_probability = 0;             // both views grey (monochrome cameras)

  // A left pixel is occluded when another surface is in front of it by more than this (px) at x - d.
  double occlusion_tolerance = 0.01;
  torch::Device device = torch::kCPU;
};

// The realistic mix used to train the shipped model: photo textures (when `photos` holds images), ground
// planes, far backgrounds, varied disparity ranges, low light, grey views and more objects.
SceneGeneratorOptions realistic_scene_options(SceneGeneratorOptions base);

struct StereoSample {
  torch::Tensor left;       // [3, H, W] float, RGB in [0, 255]
  torch::Tensor right;      // [3, H, W] float, RGB in [0, 255]
  torch::Tensor disparity;  // [1, H, W] float, left-view disparity in px, exact at pixel centres
  // [1, H, W] float: 1 where the left pixel's surface point is visible in the right view (not occluded and
  // 0 <= x - d <= W - 1), 0 elsewhere.
  torch::Tensor valid;
  // [1, H, W] int64: which surface each left pixel shows (0 = back plane, then the layers in drawing order).
  // Object boundaries for boundary-aware losses, and what the exactness tests erode by.
  torch::Tensor surface;
  // false: a real pair without ground truth (disparity and valid all zero), trained by the photometric loss.
  bool labelled = true;
};

// A camera moving past the scene, per frame: every surface appears shifted by pan_px + lateral * d px
// horizontally (d: its disparity at its centre, so near surfaces move more) and pan_y_px vertically. The back
// plane and the ground keep their disparity and scroll their texture (they must keep covering the view);
// every other surface moves with its shape. Each frame is rendered as a scene, so its ground truth is exact.
struct CameraMotion {
  double pan_px = 0;    // a turning camera: every surface alike
  double pan_y_px = 0;
  double lateral = 0;   // a sideways translation, in baselines per frame (d px of shift per baseline)
};

class SceneGenerator {
 public:
  // Throws std::invalid_argument for inconsistent options (sizes, disparity range, layer counts, slopes).
  explicit SceneGenerator(SceneGeneratorOptions options, uint64_t seed = 0);

  // sample(0), sample(1), ... in turn (not thread-safe: one generator per loader thread, or use sample()).
  StereoSample next();
  // Deterministic: the same (seed, index) gives the same sample with the same libtorch version. Const and
  // free of shared state, so data-loader threads may call it concurrently with distinct indices. It runs many
  // small tensor ops: loader threads are best run with at::set_num_threads(1) (about 0.3 s of one core at
  // 256x512), as OpenMP barriers on a busy machine slow it down many times over.
  StereoSample sample(uint64_t index) const;
  // Frame `frame` of scene `index` seen by a moving camera; frame 0 is sample(index). The frames share the
  // scene and the cameras' response, and differ in position and sensor noise.
  StereoSample sample_in_motion(uint64_t index, int64_t frame, const CameraMotion& motion) const;

  const SceneGeneratorOptions& options() const { return options_; }

 private:
  SceneGeneratorOptions options_;
  uint64_t seed_;
  uint64_t next_index_ = 0;
};

}  // namespace mlg_stereo
