// Procedural colour textures evaluated analytically at real-valued surface coordinates, so that the left and
// right views sample one continuous function and agree to sub-pixel precision. Every pattern is band-limited
// (finest wavelength and sharpest edge bounded in pixels) so that sampling at pixel centres does not alias.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/training/texture_bank.hpp"
#include "scene_random.hpp"

namespace mlg_stereo {
namespace training_detail {

// Multi-octave value noise: each octave is a periodic random lattice with quintic interpolation (C2, so its
// bilinear resampling error is small) and its own offset, so octaves never align at the origin.
struct NoiseField {
  std::vector<torch::Tensor> lattices;  // per octave: [channels, period * period], values in [-1, 1]
  std::vector<double> wavelengths;      // px per lattice cell
  std::vector<double> amplitudes;       // normalised to sum 1
  std::vector<std::array<double, 2>> offsets;
  int64_t channels = 1;
};

enum class PatternKind { Flat, Noise, Stripes, Checker, Blobs, Photo };

struct ProceduralTexture {
  PatternKind kind = PatternKind::Flat;
  double angle = 0;        // rotation of the pattern frame (radians)
  double wavelength = 16;  // stripes and checker period, px
  double sharpness = 1;    // tanh / sigmoid gain, bounded by the minimum edge width
  double phase = 0;
  double threshold = 0;    // blobs: level of the noise field where the two colours meet
  double warp = 0;         // stripes: phase modulation by pattern_noise, in periods
  std::array<double, 3> colour_a{}, colour_b{};  // RGB in [0, 255]
  double colour_noise_amplitude = 0;             // grey levels
  NoiseField pattern_noise;                      // 1 channel
  NoiseField colour_noise;                       // 3 channels
  // Photo: an image of the texture bank, sampled bilinearly (a continuous function, so both views agree) and
  // mirrored beyond its borders. One texel spans photo_scale px of the surface.
  torch::Tensor photo;  // [1, 3, h, w] float, 0..255, on the generator's device
  double photo_scale = 1;
  std::array<double, 2> photo_offset{};  // texel coordinates of the surface origin
  std::array<double, 3> photo_gain{1, 1, 1};
  double photo_contrast = 1;  // < 1 pulls the photo towards its mean: weakly textured real surfaces
};

struct TextureLimits {
  double min_wavelength = 4.5;  // px: finest noise octave and narrowest stripe period
  double min_edge_width = 2.0;  // px: 10-90 % width of stripe, checker and blob edges
  double flat_probability = 0.1;
  const TextureBank* photos = nullptr;  // used with photo_probability when it holds images
  double photo_probability = 0;
};

// Draws a texture; lattices come from `generator` (CPU), scalar parameters from `rng`.
ProceduralTexture random_texture(SceneRandom& rng, at::Generator& generator, const TextureLimits& limits,
                                 const torch::Device& device);

// u, v: surface coordinates in px, any equal shape S (float). Returns [3, S...] RGB in [0, 255].
torch::Tensor evaluate_texture(const ProceduralTexture& texture, const torch::Tensor& u, const torch::Tensor& v);

// Sum of the octaves, [channels, S...], roughly in [-1, 1]. Exposed for the blob pattern and the tests.
torch::Tensor evaluate_noise(const NoiseField& field, const torch::Tensor& u, const torch::Tensor& v);

}  // namespace training_detail
}  // namespace mlg_stereo
