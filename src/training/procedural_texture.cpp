#include "procedural_texture.hpp"

#include <algorithm>
#include <cmath>

namespace mlg_stereo {
namespace training_detail {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Lattice cells before an octave repeats: 64 wavelengths, far beyond any surface at the finest octaves.
constexpr int64_t kPeriod = 64;
// Steepest slope of value noise with values in [-1, 1] and quintic fade: 2 * 15/8 per lattice cell.
constexpr double kNoiseMaxSlope = 3.75;

torch::Tensor fade(const torch::Tensor& t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

// One octave at (u, v): [channels, S...] where S is the broadcast shape of u and v.
torch::Tensor value_noise_octave(const torch::Tensor& lattice, double wavelength, const std::array<double, 2>& offset,
                                 const torch::Tensor& u, const torch::Tensor& v) {
  const auto su = (u + offset[0]) / wavelength;
  const auto sv = (v + offset[1]) / wavelength;
  const auto fu = su.floor();
  const auto fv = sv.floor();
  const auto tu = fade(su - fu);
  const auto tv = fade(sv - fv);
  const auto iu = fu.to(torch::kLong);
  const auto iv = fv.to(torch::kLong);
  // remainder() is non-negative for a positive divisor, so negative coordinates wrap correctly.
  const auto col0 = iu.remainder(kPeriod);
  const auto col1 = (iu + 1).remainder(kPeriod);
  const auto row0 = iv.remainder(kPeriod) * kPeriod;
  const auto row1 = (iv + 1).remainder(kPeriod) * kPeriod;
  const auto corner = [&lattice](const torch::Tensor& index) {
    std::vector<int64_t> shape{lattice.size(0)};
    for (const auto s : index.sizes()) shape.push_back(s);
    return lattice.index_select(1, index.reshape(-1)).view(shape);
  };
  const auto c00 = corner(row0 + col0);
  const auto c01 = corner(row0 + col1);
  const auto c10 = corner(row1 + col0);
  const auto c11 = corner(row1 + col1);
  const auto top = c00 + (c01 - c00) * tu;
  const auto bottom = c10 + (c11 - c10) * tu;
  return top + (bottom - top) * tv;
}

// Octaves from base_wavelength down by halves while they stay >= min_wavelength (at least one octave).
NoiseField random_noise(SceneRandom& rng, at::Generator& generator, int64_t channels, double base_wavelength,
                        double min_wavelength, double persistence, int max_octaves, const torch::Device& device) {
  NoiseField field;
  field.channels = channels;
  double wavelength = std::max(base_wavelength, min_wavelength);
  double amplitude = 1.0;
  double total = 0.0;
  for (int octave = 0; octave < max_octaves && (octave == 0 || wavelength >= min_wavelength); ++octave) {
    auto lattice = torch::rand({channels, kPeriod * kPeriod}, generator, torch::kFloat).mul_(2.0).sub_(1.0);
    field.lattices.push_back(lattice.to(device));
    field.wavelengths.push_back(wavelength);
    field.amplitudes.push_back(amplitude);
    field.offsets.push_back({rng.uniform(0.0, kPeriod * wavelength), rng.uniform(0.0, kPeriod * wavelength)});
    total += amplitude;
    amplitude *= persistence;
    wavelength *= 0.5;
  }
  for (auto& a : field.amplitudes) a /= total;
  return field;
}

// Worst-case gradient magnitude of a noise field, per px.
double max_noise_slope(const NoiseField& field) {
  double slope = 0.0;
  for (size_t i = 0; i < field.wavelengths.size(); ++i)
    slope += field.amplitudes[i] * kNoiseMaxSlope / field.wavelengths[i];
  return slope;
}

PatternKind random_kind(SceneRandom& rng, double flat_probability) {
  if (rng.chance(flat_probability)) return PatternKind::Flat;
  const double r = rng.uniform();
  if (r < 0.35) return PatternKind::Noise;
  if (r < 0.55) return PatternKind::Stripes;
  if (r < 0.70) return PatternKind::Checker;
  return PatternKind::Blobs;
}

std::array<double, 3> random_colour(SceneRandom& rng) {
  return {rng.uniform(0.0, 255.0), rng.uniform(0.0, 255.0), rng.uniform(0.0, 255.0)};
}

// Low contrast a quarter of the time: weakly textured surfaces are a case the network must learn.
std::array<double, 3> second_colour(SceneRandom& rng, const std::array<double, 3>& first) {
  if (!rng.chance(0.25)) return random_colour(rng);
  std::array<double, 3> c{};
  for (int i = 0; i < 3; ++i) c[i] = std::clamp(first[i] + rng.symmetric(40.0), 0.0, 255.0);
  return c;
}

// Periodic patterns: the 10-90 % width of tanh(k sin(2 pi x / period)) is about 0.35 period / k px.
void draw_periodic(ProceduralTexture& t, SceneRandom& rng, at::Generator& generator, const TextureLimits& limits,
                   const torch::Device& device) {
  const double min_period = std::max(1.5 * limits.min_wavelength, 3.0 * limits.min_edge_width);
  t.wavelength = rng.log_uniform(min_period, std::max(min_period, 64.0));
  double k_max = 0.35 * t.wavelength / limits.min_edge_width;
  if (t.kind == PatternKind::Stripes && rng.chance(0.5)) {
    // Phase modulation by smooth noise (>= 4 periods per cell) makes wavy stripes; it steepens edges by <= 1.5x.
    t.warp = rng.uniform(0.1, 0.5);
    t.pattern_noise = random_noise(rng, generator, 1, rng.uniform(4.0, 8.0) * t.wavelength,
                                   4.0 * t.wavelength, 0.5, 2, device);
    k_max /= 1.5;
  }
  t.sharpness = k_max < 1.0 ? k_max : rng.uniform(1.0, k_max);
}

void draw_blobs(ProceduralTexture& t, SceneRandom& rng, at::Generator& generator, const TextureLimits& limits,
                const torch::Device& device) {
  const double base = rng.log_uniform(16.0, 96.0);
  t.pattern_noise = random_noise(rng, generator, 1, base, std::max(limits.min_wavelength, base / 4.0),
                                 rng.uniform(0.3, 0.6), 3, device);
  t.threshold = rng.symmetric(0.15);
  // sigmoid(k n) spans 10-90 % over 4.4 / (k |grad n|) px; twice the worst case slope is rarely reached.
  const double k_max = 2.0 * 4.4 / (max_noise_slope(t.pattern_noise) * limits.min_edge_width);
  t.sharpness = rng.uniform(0.5, 1.0) * k_max;
}

// A bank photo at 1-3 px per texel (more on surfaces that the right view compresses, as for the procedural
// band limit: min_wavelength grows with the stretch), with its own gain, colour balance and contrast.
void draw_photo(ProceduralTexture& t, SceneRandom& rng, const TextureLimits& limits, const torch::Device& device) {
  const auto& images = limits.photos->images;
  const auto& image = images[static_cast<size_t>(rng.integer(0, static_cast<int64_t>(images.size()) - 1))];
  t.photo = image.to(device, torch::kFloat).unsqueeze(0);  // [1, 3, h, w]
  const double stretch = limits.min_wavelength / 4.5;
  t.photo_scale = std::max(1.0, stretch) * rng.log_uniform(1.0, 3.0);
  t.photo_offset = {rng.uniform(0.0, static_cast<double>(image.size(2))),
                    rng.uniform(0.0, static_cast<double>(image.size(1)))};
  const double gain = rng.log_uniform(0.5, 1.6);
  for (auto& g : t.photo_gain) g = gain * (1.0 + rng.symmetric(0.08));
  t.photo_contrast = rng.chance(0.2) ? rng.uniform(0.15, 0.6) : 1.0;
}

// Bilinear, mirrored sample of the photo at rotated surface coordinates (ur, vr), any equal shape S.
torch::Tensor photo_value(const ProceduralTexture& t, const torch::Tensor& ur, const torch::Tensor& vr) {
  namespace F = torch::nn::functional;
  const auto h = static_cast<double>(t.photo.size(2));
  const auto w = static_cast<double>(t.photo.size(3));
  const auto sizes = ur.sizes().vec();
  const auto tx = ur.reshape({-1}) / t.photo_scale + t.photo_offset[0];  // texels, [N]
  const auto ty = vr.reshape({-1}) / t.photo_scale + t.photo_offset[1];
  const auto grid = torch::stack({tx * (2.0 / (w - 1.0)) - 1.0, ty * (2.0 / (h - 1.0)) - 1.0}, -1).view({1, 1, -1, 2});
  auto sampled = F::grid_sample(t.photo, grid,
                                F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kReflection)
                                    .align_corners(true));  // [1, 3, 1, N]
  std::vector<int64_t> shape{3};
  shape.insert(shape.end(), sizes.begin(), sizes.end());
  auto colour = sampled.view(shape);
  if (t.photo_contrast < 1.0) {
    const auto mean = colour.mean();
    colour = mean + (colour - mean) * t.photo_contrast;
  }
  std::vector<int64_t> column(shape.size(), 1);
  column[0] = 3;
  return colour * torch::tensor({t.photo_gain[0], t.photo_gain[1], t.photo_gain[2]}, colour.options()).view(column);
}

torch::Tensor pattern_value(const ProceduralTexture& t, const torch::Tensor& u, const torch::Tensor& v) {
  switch (t.kind) {
    case PatternKind::Flat:
      return torch::zeros_like(u + v);
    case PatternKind::Noise:
      return 0.5 + 0.5 * torch::tanh(t.sharpness * evaluate_noise(t.pattern_noise, u, v).squeeze(0));
    case PatternKind::Stripes: {
      auto cycles = u / t.wavelength;
      if (t.warp > 0.0) cycles = cycles + t.warp * evaluate_noise(t.pattern_noise, u, v).squeeze(0);
      return 0.5 + 0.5 * torch::tanh(t.sharpness * torch::sin(2.0 * kPi * cycles + t.phase));
    }
    case PatternKind::Checker: {
      const auto a = torch::tanh(t.sharpness * torch::sin(2.0 * kPi * u / t.wavelength + t.phase));
      const auto b = torch::tanh(t.sharpness * torch::sin(2.0 * kPi * v / t.wavelength + t.phase));
      return 0.5 + 0.5 * a * b;
    }
    case PatternKind::Blobs:
      return torch::sigmoid(t.sharpness * (evaluate_noise(t.pattern_noise, u, v).squeeze(0) - t.threshold));
    case PatternKind::Photo:
      break;  // evaluated in colour by photo_value
  }
  return torch::zeros_like(u + v);
}

// [3] colour as [3, 1, ..., 1] to broadcast against a pattern of `dims` dimensions.
torch::Tensor colour_column(const std::array<double, 3>& c, int64_t dims, const torch::TensorOptions& options) {
  std::vector<int64_t> shape(static_cast<size_t>(dims) + 1, 1);
  shape[0] = 3;
  return torch::tensor({c[0], c[1], c[2]}, options).view(shape);
}

}  // namespace

torch::Tensor evaluate_noise(const NoiseField& field, const torch::Tensor& u, const torch::Tensor& v) {
  torch::Tensor sum;
  for (size_t i = 0; i < field.lattices.size(); ++i) {
    auto octave = value_noise_octave(field.lattices[i], field.wavelengths[i], field.offsets[i], u, v) *
                  field.amplitudes[i];
    sum = sum.defined() ? sum + octave : octave;
  }
  return sum;
}

ProceduralTexture random_texture(SceneRandom& rng, at::Generator& generator, const TextureLimits& limits,
                                 const torch::Device& device) {
  ProceduralTexture t;
  // Only drawn when photos are in use, so scenes without a bank stay what they were.
  const bool photo = limits.photos != nullptr && !limits.photos->images.empty() && limits.photo_probability > 0.0 &&
                     rng.chance(limits.photo_probability);
  if (photo) {
    t.kind = PatternKind::Photo;
    t.angle = rng.uniform(0.0, 2.0 * kPi);
    draw_photo(t, rng, limits, device);
    return t;
  }
  t.kind = random_kind(rng, limits.flat_probability);
  t.angle = rng.uniform(0.0, 2.0 * kPi);
  t.phase = rng.uniform(0.0, 2.0 * kPi);
  t.colour_a = random_colour(rng);
  t.colour_b = second_colour(rng, t.colour_a);
  switch (t.kind) {
    case PatternKind::Flat:
    case PatternKind::Photo:  // drawn above
      break;
    case PatternKind::Noise:
      t.pattern_noise = random_noise(rng, generator, 1, rng.log_uniform(8.0, 160.0), limits.min_wavelength,
                                     rng.uniform(0.35, 0.7), 6, device);
      t.sharpness = rng.uniform(1.5, 3.0);  // tanh gain: noise values are mostly within +-0.5
      break;
    case PatternKind::Stripes:
    case PatternKind::Checker:
      draw_periodic(t, rng, generator, limits, device);
      break;
    case PatternKind::Blobs:
      draw_blobs(t, rng, generator, limits, device);
      break;
  }
  // Colourful fine detail on top of the pattern; a flat surface keeps only a trace of it (nearly textureless).
  t.colour_noise_amplitude = t.kind == PatternKind::Flat ? rng.uniform(0.0, 6.0) : rng.uniform(0.0, 50.0);
  t.colour_noise = random_noise(rng, generator, 3, rng.log_uniform(6.0, 128.0), limits.min_wavelength,
                                rng.uniform(0.3, 0.7), 6, device);
  return t;
}

torch::Tensor evaluate_texture(const ProceduralTexture& t, const torch::Tensor& u, const torch::Tensor& v) {
  const double c = std::cos(t.angle);
  const double s = std::sin(t.angle);
  const auto ur = u * c - v * s;  // S (broadcast of u and v)
  const auto vr = u * s + v * c;
  if (t.kind == PatternKind::Photo) return photo_value(t, ur, vr).clamp_(0.0, 255.0);
  const auto pattern = pattern_value(t, ur, vr);  // S
  const auto options = pattern.options();
  const auto a = colour_column(t.colour_a, pattern.dim(), options);
  const auto b = colour_column(t.colour_b, pattern.dim(), options);
  auto colour = a + (b - a) * pattern.unsqueeze(0);  // [3, S...]
  if (t.colour_noise_amplitude > 0.0 && !t.colour_noise.lattices.empty())
    colour = colour + t.colour_noise_amplitude * evaluate_noise(t.colour_noise, ur, vr);
  return colour.clamp_(0.0, 255.0);
}

}  // namespace training_detail
}  // namespace mlg_stereo
