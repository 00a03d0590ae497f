#include "mlg_stereo/network/full_resolution_refinement.hpp"

#include <stdexcept>
#include <string>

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

torch::Tensor refinement_features(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& disparity,
                                  int64_t max_offset) {
  check_inputs(left, right, disparity);
  const auto w = left.size(3);
  const auto xs = torch::arange(w, left.options()).view({1, 1, 1, w});
  std::vector<torch::Tensor> channels{left, sample_along_rows(right, xs - disparity)};
  for (int64_t o = -max_offset; o <= max_offset; ++o) {
    const auto warped = sample_along_rows(right, xs - disparity - static_cast<double>(o));
    channels.push_back(10.0 * F::avg_pool2d((left - warped).abs(), F::AvgPool2dFuncOptions(3).stride(1).padding(1)));
  }
  const auto mean = F::avg_pool2d(disparity, F::AvgPool2dFuncOptions(5).stride(1).padding(2));
  channels.push_back((disparity - mean).clamp(-8, 8) / 8.0);
  return torch::cat(channels, 1);  // B x (2 * max_offset + 4) x H x W
}

FullResolutionRefinementImpl::FullResolutionRefinementImpl(const FullResolutionRefinementOptions& options)
    : options_(options) {
  const auto c = options.channels;
  const auto cells = options.fold * options.fold;
  input_ = register_module(
      "inp", nn::Conv2d(nn::Conv2dOptions(refinement_feature_channels(options.max_offset) * cells, c, 3).padding(1)));
  blocks_ = register_module("blocks", nn::ModuleList());
  for (const auto d : kDilations) blocks_->push_back(nn::Conv2d(nn::Conv2dOptions(c, c, 3).padding(d).dilation(d)));
  output_ = register_module("out", nn::Conv2d(nn::Conv2dOptions(c, cells, 3).padding(1)));
}

torch::Tensor FullResolutionRefinementImpl::residual(const torch::Tensor& features) {
  if (features.dim() != 4 || features.size(1) != refinement_feature_channels(options_.max_offset)) {
    throw std::invalid_argument("full-resolution refinement: features must be B x " +
                                std::to_string(refinement_feature_channels(options_.max_offset)) + " x H x W, got " +
                                described(features));
  }
  const auto u = options_.fold;
  const auto h = features.size(2), w = features.size(3);
  auto x = features;
  if (u > 1) {  // B x C x H x W -> B x C u^2 x ceil(H / u) x ceil(W / u), the edges replicated to a multiple of u
    x = F::pad(x, F::PadFuncOptions({0, (u - w % u) % u, 0, (u - h % u) % u}).mode(torch::kReplicate));
    x = F::pixel_unshuffle(x, F::PixelUnshuffleFuncOptions(u));
  }
  x = x.to(input_->weight.scalar_type());                             // bf16 where the weights are (CPU inference)
  if (x.is_cpu()) x = x.contiguous(at::MemoryFormat::ChannelsLast);  // oneDNN's layout: no reorders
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
                                                    const torch::Tensor& disparity) {
  return disparity + residual(refinement_features(left, right, disparity, options_.max_offset));
}

}  // namespace mlg_stereo
