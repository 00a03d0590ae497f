#include "mlg_stereo/training/jpeg_artefacts.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace mlg_stereo {
namespace {

namespace F = torch::nn::functional;

// ITU-T T.81 Annex K tables (row-major, the 8x8 frequency grid).
constexpr float kLuminance[64] = {16, 11, 10, 16, 24,  40,  51,  61,  12, 12, 14, 19, 26,  58,  60,  55,
                                  14, 13, 16, 24, 40,  57,  69,  56,  14, 17, 22, 29, 51,  87,  80,  62,
                                  18, 22, 37, 56, 68,  109, 103, 77,  24, 35, 55, 64, 81,  104, 113, 92,
                                  49, 64, 78, 87, 103, 121, 120, 101, 72, 92, 95, 98, 112, 100, 103, 99};
constexpr float kChrominance[64] = {17, 18, 24, 47, 99, 99, 99, 99, 18, 21, 26, 66, 99, 99, 99, 99,
                                    24, 26, 56, 99, 99, 99, 99, 99, 47, 66, 99, 99, 99, 99, 99, 99,
                                    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99,
                                    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99};

// libjpeg's jpeg_quality_scaling and the clamping of baseline tables to 1..255.
torch::Tensor quantisation_table(const float* base, int quality) {
  const int scale = quality < 50 ? 5000 / quality : 200 - 2 * quality;
  auto t = torch::empty({8, 8});
  auto* p = t.data_ptr<float>();
  for (int i = 0; i < 64; ++i) p[i] = std::clamp(std::floor((base[i] * scale + 50.0f) / 100.0f), 1.0f, 255.0f);
  return t;
}

// Orthonormal DCT-II basis: row u, column x.
torch::Tensor dct_basis() {
  auto c = torch::empty({8, 8});
  auto* p = c.data_ptr<float>();
  for (int u = 0; u < 8; ++u) {
    const double a = u == 0 ? std::sqrt(1.0 / 8.0) : std::sqrt(2.0 / 8.0);
    for (int x = 0; x < 8; ++x) p[u * 8 + x] = static_cast<float>(a * std::cos((2 * x + 1) * u * M_PI / 16.0));
  }
  return c;
}

// One plane [H, W] (H, W multiples of 8), level-shifted: quantised in the DCT domain and transformed back.
torch::Tensor quantise_plane(const torch::Tensor& plane, const torch::Tensor& table) {
  static const torch::Tensor c = dct_basis();
  const auto h = plane.size(0), w = plane.size(1);
  auto blocks = (plane - 128.0f).reshape({h / 8, 8, w / 8, 8}).permute({0, 2, 1, 3});  // [H/8, W/8, 8, 8]
  auto coefficients = torch::matmul(torch::matmul(c, blocks), c.t());
  coefficients = torch::round(coefficients / table) * table;
  blocks = torch::matmul(torch::matmul(c.t(), coefficients), c);
  return blocks.permute({0, 2, 1, 3}).reshape({h, w}) + 128.0f;
}

torch::Tensor pad_to(const torch::Tensor& planes, int64_t multiple) {
  const auto h = planes.size(-2), w = planes.size(-1);
  const auto ph = (multiple - h % multiple) % multiple, pw = (multiple - w % multiple) % multiple;
  if (ph == 0 && pw == 0) return planes;
  return F::pad(planes.unsqueeze(0), F::PadFuncOptions({0, pw, 0, ph}).mode(torch::kReplicate)).squeeze(0);
}

}  // namespace

torch::Tensor jpeg_round_trip(const torch::Tensor& rgb, int quality) {
  if (quality < 1 || quality > 100) throw std::invalid_argument("jpeg_round_trip: quality " + std::to_string(quality) + " is not in 1..100");
  if (rgb.dim() != 3 || rgb.size(0) != 3 || rgb.size(1) < 1 || rgb.size(2) < 1) {
    throw std::invalid_argument("jpeg_round_trip: expected a [3, H, W] image");
  }
  const auto h = rgb.size(1), w = rgb.size(2);
  const auto in = pad_to(torch::round(rgb.to(torch::kCPU, torch::kFloat).clamp(0, 255)), 16);  // whole 16x16 MCUs
  const auto r = in[0], g = in[1], b = in[2];
  const auto y = 0.299f * r + 0.587f * g + 0.114f * b;
  auto cb = 128.0f - 0.168736f * r - 0.331264f * g + 0.5f * b;
  auto cr = 128.0f + 0.5f * r - 0.418688f * g - 0.081312f * b;
  // 4:2:0: chroma averaged over 2x2, coded at half size, interpolated back (libjpeg's fancy upsampling).
  auto chroma = F::avg_pool2d(torch::stack({cb, cr}).unsqueeze(0), F::AvgPool2dFuncOptions(2));  // [1, 2, H/2, W/2]
  const auto ltable = quantisation_table(kLuminance, quality), ctable = quantisation_table(kChrominance, quality);
  const auto y2 = quantise_plane(y, ltable);
  chroma = torch::stack({quantise_plane(chroma[0][0], ctable), quantise_plane(chroma[0][1], ctable)}).unsqueeze(0);
  chroma = F::interpolate(chroma, F::InterpolateFuncOptions()
                                      .size(std::vector<int64_t>{in.size(1), in.size(2)})
                                      .mode(torch::kBilinear)
                                      .align_corners(false))
               .squeeze(0);
  const auto cb2 = chroma[0] - 128.0f, cr2 = chroma[1] - 128.0f;
  auto out = torch::stack({y2 + 1.402f * cr2, y2 - 0.344136f * cb2 - 0.714136f * cr2, y2 + 1.772f * cb2});
  return torch::round(out.clamp(0, 255)).slice(1, 0, h).slice(2, 0, w).contiguous();
}

}  // namespace mlg_stereo
