// Training augmentation after IGEV/RAFT-Stereo's augmentor: random spatial scale with stretch, random crop,
// small vertical jitter of the right view, colour jitter (symmetric or per view), and occluding rectangles
// painted into the right view, JPEG artefacts. Deterministic per (seed, index), libtorch only.
#pragma once

#include <cstdint>

#include "mlg_stereo/training/scene_generator.hpp"

namespace mlg_stereo {

struct AugmentationOptions {
  int64_t crop_height = 128, crop_width = 256;
  // Spatial: scale = 2^U(min, max) per sample, x and y stretched apart by 2^U(-max_stretch, max_stretch)
  // with probability stretch_probability; clamped so the scaled image still covers the crop.
  bool spatial = true;
  double min_log2_scale = -0.2, max_log2_scale = 0.4;
  double max_log2_stretch = 0.2, stretch_probability = 0.8;
  // Right view crop moved by up to this many rows (integer), with this probability: imperfect rectification.
  int64_t max_vertical_jitter = 1;
  double vertical_jitter_probability = 0.5;
  // torchvision ColorJitter ranges; asymmetric_probability: the views get independent draws.
  bool colour = true;
  double brightness = 0.4, contrast = 0.4, saturation_min = 0.0, saturation_max = 1.4, hue = 0.5 / 3.14159265;
  double asymmetric_probability = 0.2;
  // RAFT's eraser: 1-2 rectangles of 50-100 px filled with the right view's mean colour.
  double eraser_probability = 0.5;
  // JPEG compression of both views at one quality drawn from [min, max] (jpeg_artefacts.hpp), last, as a
  // camera or image transport would apply it. 0 keeps earlier runs' data unchanged.
  double jpeg_probability = 0.0;
  int64_t jpeg_min_quality = 30, jpeg_max_quality = 95;
};

// The options for pairs trained by the photometric loss (no ground truth): the right view must stay a
// re-rendering of the left one, so no row jitter, no painted rectangles, one colour draw for both views and
// no extra compression (real frames bring their own).
AugmentationOptions photometric_augmentation(AugmentationOptions options);

// Returns a crop_height x crop_width sample. Disparity is scaled with x; a pixel stays valid only where its
// whole bilinear footprint was valid and on one surface (so no fake disparities appear at edges).
// Throws std::invalid_argument when the sample is smaller than 16 px or the options are inconsistent.
StereoSample augment_sample(const StereoSample& sample, const AugmentationOptions& options, uint64_t seed);

}  // namespace mlg_stereo
