#include "mlg_stereo/network/full_resolution_refinement.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <ATen/Parallel.h>

#include "mlg_stereo/common/json.hpp"

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace mlg_stereo {
namespace {

constexpr int64_t kDilations[] = {1, 2, 4, 8, 1, 1};
constexpr double kLeak = 0.2;

// image B x 1 x H x W sampled at x_src (B x 1 x H x W, px along each row): linear between the two neighbours,
// clamped to the row's ends (the border value outside).
torch::Tensor sample_along_rows(const torch::Tensor& image, const torch::Tensor& x_src) {
  const auto w = image.size(3);
  const auto x = x_src.clamp(0, static_cast<double>(w - 1));
  const auto x0 = x.floor().clamp_max(static_cast<double>(w - 2 > 0 ? w - 2 : 0));
  const auto a = x - x0;
  const auto i0 = x0.to(torch::kLong);
  const auto i1 = (i0 + 1).clamp_max(w - 1);
  return image.gather(3, i0) * (1 - a) + image.gather(3, i1) * a;
}

// The CPU fast path of refinement_features (float tensors without autograd), for one image of h x w: one pass
// over the pixels warps the right image at every offset. The offsets are whole pixels, so every offset shares a
// pixel's interpolation weight and only its two neighbours' indices move; indices are clamped to the row, which
// is sample_along_rows' border rule. Writes warped0 (h x w, offset 0) and differences ((2 k + 1) x h x w,
// |left - warped| per offset).
void warp_differences_cpu(const float* left, const float* right, const float* disparity, int64_t h, int64_t w,
                          int64_t k, float* warped0, float* differences) {
  const int64_t n = 2 * k + 1, plane = h * w;
  const float lowest = -static_cast<float>(w + k + 2), highest = static_cast<float>(2 * w + k + 2);
  at::parallel_for(0, h, 16, [&](int64_t begin, int64_t end) {
    for (int64_t y = begin; y < end; ++y) {
      const int64_t offset = y * w;
      const float* rr = right + offset;
      for (int64_t x = 0; x < w; ++x) {
        float p = static_cast<float>(x) - disparity[offset + x];
        if (!(p > lowest)) p = lowest;  // also NaN: a far, clamped sample rather than an undefined index
        if (p > highest) p = highest;
        const float base = std::floor(p), a = p - base;
        const float lx = left[offset + x];
        for (int64_t i = 0; i < n; ++i) {  // offset o = i - k samples at p - o
          const int64_t i0 = static_cast<int64_t>(base) - (i - k);
          const float v0 = rr[std::min(std::max<int64_t>(i0, 0), w - 1)];
          const float v1 = rr[std::min(std::max<int64_t>(i0 + 1, 0), w - 1)];
          const float v = v0 + a * (v1 - v0);
          if (i == k) warped0[offset + x] = v;
          differences[i * plane + offset + x] = std::abs(lx - v);
        }
      }
    }
  });
}

// dst = scale x the 3x3 mean of src (h x w, zeros outside, / 9 as avg_pool2d's count_include_pad); src is
// overwritten with its horizontal sums.
void box3_mean(float* src, float* dst, int64_t h, int64_t w, float scale) {
  for (int64_t y = 0; y < h; ++y) {
    float* row = src + y * w;
    float previous = 0;
    for (int64_t x = 0; x < w; ++x) {
      const float here = row[x];
      row[x] = previous + here + (x + 1 < w ? row[x + 1] : 0.f);
      previous = here;
    }
  }
  const float s = scale / 9.f;
  for (int64_t y = 0; y < h; ++y) {
    const float* above = y > 0 ? src + (y - 1) * w : nullptr;
    const float* below = y + 1 < h ? src + (y + 1) * w : nullptr;
    const float* row = src + y * w;
    float* out = dst + y * w;
    for (int64_t x = 0; x < w; ++x) out[x] = s * (row[x] + (above ? above[x] : 0.f) + (below ? below[x] : 0.f));
  }
}

// refinement_features on the CPU path: B x (2 k + 4) x H x W written in place, no concatenation.
torch::Tensor features_cpu(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& disparity,
                           int64_t k, const torch::Tensor& deviation) {
  const int64_t b = left.size(0), h = left.size(2), w = left.size(3), n = 2 * k + 1, c = n + 3;
  auto out = torch::empty({b, c, h, w}, left.options());
  auto differences = torch::empty({b, n, h, w}, left.options());
  out.slice(1, 0, 1).copy_(left);
  out.slice(1, c - 1, c).copy_(deviation);
  float* o = out.data_ptr<float>();
  float* diff = differences.data_ptr<float>();
  const int64_t plane = h * w;
  for (int64_t i = 0; i < b; ++i) {  // each image's warp at offset 0 is its channel 1
    warp_differences_cpu(left.data_ptr<float>() + i * plane, right.data_ptr<float>() + i * plane,
                         disparity.data_ptr<float>() + i * plane, h, w, k, o + (i * c + 1) * plane,
                         diff + i * n * plane);
  }
  at::parallel_for(0, b * n, 1, [&](int64_t begin, int64_t end) {
    for (int64_t p = begin; p < end; ++p) {
      box3_mean(diff + p * plane, o + ((p / n) * c + 2 + p % n) * plane, h, w, 10.f);
    }
  });
  return out;
}

bool use_cpu_kernel(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& disparity) {
  for (const auto* t : {&left, &right, &disparity}) {
    if (!t->is_cpu() || t->scalar_type() != torch::kFloat32 || !t->is_contiguous() || t->requires_grad()) return false;
  }
  return true;
}

// F::pixel_unshuffle: B x C x H x W (H, W multiples of u) -> B x C u^2 x H / u x W / u, channel c u^2 + i u + j
// holding pixel (y u + i, x u + j); then the cast to `dtype`, in channels-last memory when `channels_last`
// (oneDNN's layout on the CPU: no reorders in the convolutions). Copying the permuted view in fp32 first is
// the fast order here (a strided copy into bf16 or channels-last directly is 3-10x slower).
torch::Tensor unshuffled(const torch::Tensor& x, int64_t u, torch::ScalarType dtype, bool channels_last) {
  const auto b = x.size(0), c = x.size(1), h = x.size(2) / u, w = x.size(3) / u;
  auto y = x;
  if (u > 1) {
    y = torch::empty({b, c, u, u, h, w}, x.options())
            .copy_(x.reshape({b, c, h, u, w, u}).permute({0, 1, 3, 5, 2, 4}))
            .view({b, c * u * u, h, w});
  }
  y = y.to(dtype);
  return channels_last ? y.contiguous(at::MemoryFormat::ChannelsLast) : y;
}

std::string described(const torch::Tensor& t) {
  std::string s = "[";
  for (int64_t i = 0; i < t.dim(); ++i) s += (i ? " x " : "") + std::to_string(t.size(i));
  return s + "]";
}

void check_inputs(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& disparity) {
  if (left.dim() != 4 || left.size(1) != 1 || !right.sizes().equals(left.sizes()) ||
      !disparity.sizes().equals(left.sizes())) {
    throw std::invalid_argument("full-resolution refinement: left, right and disparity must be B x 1 x H x W of one "
                                "size, got " + described(left) + ", " + described(right) + ", " + described(disparity));
  }
}

torch::Tensor leaky(const torch::Tensor& x, bool in_place) {
  return in_place ? F::leaky_relu(x, F::LeakyReLUFuncOptions().negative_slope(kLeak).inplace(true))
                  : F::leaky_relu(x, F::LeakyReLUFuncOptions().negative_slope(kLeak));
}

}  // namespace

std::string refinement_options_to_json(const FullResolutionRefinementOptions& options) {
  JsonValue j = JsonValue::object();
  j["channels"] = options.channels;
  j["fold"] = options.fold;
  j["max_offset"] = options.max_offset;
  j["max_residual"] = options.max_residual;
  if (options.sgbm_input) j["sgbm_input"] = true;  // absent: the files written before the key read the same
  return dump_json(j, 2);
}

FullResolutionRefinementOptions refinement_options_from_json(const std::string& json, const std::string& where) {
  FullResolutionRefinementOptions o;
  try {
    const auto j = parse_json(json);
    o.channels = j.at("channels").as_int();
    o.fold = j.at("fold").as_int();
    o.max_offset = j.at("max_offset").as_int();
    o.max_residual = j.at("max_residual").as_number();
    o.sgbm_input = j.bool_or("sgbm_input", false);
  } catch (const std::exception& e) {
    throw std::runtime_error(where + ": full-resolution refinement options: " + e.what());
  }
  if (o.channels < 1 || o.channels > 1024 || o.fold < 1 || o.fold > 8 || o.max_offset < 0 || o.max_offset > 32 ||
      !(o.max_residual > 0 && o.max_residual <= 64)) {
    throw std::runtime_error(where + ": full-resolution refinement options out of range (channels 1..1024, fold "
                             "1..8, max_offset 0..32, max_residual in (0, 64]): " + json);
  }
  return o;
}

int64_t refinement_feature_channels(int64_t max_offset) { return 2 * max_offset + 4; }

int64_t refinement_input_channels(const FullResolutionRefinementOptions& options) {
  return refinement_feature_channels(options.max_offset) + (options.sgbm_input ? 2 : 0);
}

torch::Tensor refinement_features(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& disparity,
                                  int64_t max_offset) {
  check_inputs(left, right, disparity);
  const auto mean = F::avg_pool2d(disparity, F::AvgPool2dFuncOptions(5).stride(1).padding(2));
  const auto deviation = (disparity - mean).clamp(-8, 8) / 8.0;
  if (use_cpu_kernel(left, right, disparity)) return features_cpu(left, right, disparity, max_offset, deviation);
  const auto w = left.size(3);
  const auto xs = torch::arange(w, left.options()).view({1, 1, 1, w});
  std::vector<torch::Tensor> channels{left, sample_along_rows(right, xs - disparity)};
  for (int64_t o = -max_offset; o <= max_offset; ++o) {
    const auto warped = sample_along_rows(right, xs - disparity - static_cast<double>(o));
    channels.push_back(10.0 * F::avg_pool2d((left - warped).abs(), F::AvgPool2dFuncOptions(3).stride(1).padding(1)));
  }
  channels.push_back(deviation);
  return torch::cat(channels, 1);  // B x (2 * max_offset + 4) x H x W
}

torch::Tensor sgbm_features(const torch::Tensor& disparity, const torch::Tensor& sgbm) {
  if (!sgbm.defined()) return torch::zeros({disparity.size(0), 2, disparity.size(2), disparity.size(3)},
                                           disparity.options());
  if (!sgbm.sizes().equals(disparity.sizes())) {
    throw std::invalid_argument("full-resolution refinement: sgbm must be the disparity's " + described(disparity) +
                                ", got " + described(sgbm));
  }
  const auto answered = torch::isfinite(sgbm);
  const auto offset = torch::where(answered, ((sgbm - disparity).clamp(-8, 8) / 8.0).to(disparity.scalar_type()),
                                   torch::zeros_like(disparity));
  return torch::cat({answered.to(disparity.scalar_type()), offset}, 1);  // B x 2 x H x W
}

torch::Tensor refinement_input_features(const FullResolutionRefinementOptions& options, const torch::Tensor& left,
                                        const torch::Tensor& right, const torch::Tensor& disparity,
                                        const torch::Tensor& sgbm) {
  auto features = refinement_features(left, right, disparity, options.max_offset);
  if (!options.sgbm_input) return features;
  return torch::cat({features, sgbm_features(disparity, sgbm)}, 1);  // B x refinement_input_channels x H x W
}

FullResolutionRefinementImpl::FullResolutionRefinementImpl(const FullResolutionRefinementOptions& options)
    : options_(options) {
  const auto c = options.channels;
  const auto cells = options.fold * options.fold;
  input_ = register_module(
      "inp", nn::Conv2d(nn::Conv2dOptions(refinement_input_channels(options) * cells, c, 3).padding(1)));
  blocks_ = register_module("blocks", nn::ModuleList());
  for (const auto d : kDilations) blocks_->push_back(nn::Conv2d(nn::Conv2dOptions(c, c, 3).padding(d).dilation(d)));
  output_ = register_module("out", nn::Conv2d(nn::Conv2dOptions(c, cells, 3).padding(1)));
}

torch::Tensor FullResolutionRefinementImpl::residual(const torch::Tensor& features) {
  if (features.dim() != 4 || features.size(1) != refinement_input_channels(options_)) {
    throw std::invalid_argument("full-resolution refinement: features must be B x " +
                                std::to_string(refinement_input_channels(options_)) + " x H x W, got " +
                                described(features));
  }
  const auto u = options_.fold;
  const auto h = features.size(2), w = features.size(3);
  auto x = features;
  if (h % u != 0 || w % u != 0) {  // the edges replicated to a multiple of u
    x = F::pad(x, F::PadFuncOptions({0, (u - w % u) % u, 0, (u - h % u) % u}).mode(torch::kReplicate));
  }
  // B x C x H x W -> B x C u^2 x ceil(H / u) x ceil(W / u), in the weights' dtype (bf16 for CPU inference)
  x = unshuffled(x, u, input_->weight.scalar_type(), x.is_cpu());
  const bool in_place = c10::InferenceMode::is_enabled();
  auto hidden = leaky(input_(x), in_place);  // B x channels x H/u x W/u
  for (const auto& block : *blocks_) {
    auto update = leaky(block->as<nn::Conv2d>()->forward(hidden), in_place);
    hidden = in_place ? hidden.add_(update) : hidden + update;
  }
  auto r = output_(hidden).to(features.scalar_type());  // B x u^2 x H/u x W/u
  if (u > 1) r = F::pixel_shuffle(r, u).slice(2, 0, h).slice(3, 0, w);  // B x 1 x H x W
  return options_.max_residual * torch::tanh(r);
}

torch::Tensor FullResolutionRefinementImpl::forward(const torch::Tensor& left, const torch::Tensor& right,
                                                    const torch::Tensor& disparity, const torch::Tensor& sgbm) {
  return disparity + residual(refinement_input_features(options_, left, right, disparity, sgbm));
}

}  // namespace mlg_stereo
