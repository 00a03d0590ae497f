#include "mlg_stereo/network/full_resolution_refinement.hpp"

#include <stdexcept>
#include <string>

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

void check_inputs(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& disparity) {
  const auto described = [](const torch::Tensor& t) {
    std::string s = "[";
    for (int64_t i = 0; i < t.dim(); ++i) s += (i ? " x " : "") + std::to_string(t.size(i));
    return s + "]";
  };
  if (left.dim() != 4 || left.size(1) != 1 || !right.sizes().equals(left.sizes()) ||
      !disparity.sizes().equals(left.sizes())) {
    throw std::invalid_argument("full-resolution refinement: left, right and disparity must be B x 1 x H x W of one "
                                "size, got " + described(left) + ", " + described(right) + ", " + described(disparity));
  }
}

}  // namespace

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
  input_ = register_module("inp", nn::Conv2d(nn::Conv2dOptions(refinement_feature_channels(options.max_offset), c, 3)
                                                 .padding(1)));
  blocks_ = register_module("blocks", nn::ModuleList());
  for (const auto d : kDilations) blocks_->push_back(nn::Conv2d(nn::Conv2dOptions(c, c, 3).padding(d).dilation(d)));
  output_ = register_module("out", nn::Conv2d(nn::Conv2dOptions(c, 1, 3).padding(1)));
}

torch::Tensor FullResolutionRefinementImpl::residual(const torch::Tensor& features) {
  auto h = F::leaky_relu(input_(features), F::LeakyReLUFuncOptions().negative_slope(kLeak));  // B x C x H x W
  for (const auto& block : *blocks_) {
    h = h + F::leaky_relu(block->as<nn::Conv2d>()->forward(h), F::LeakyReLUFuncOptions().negative_slope(kLeak));
  }
  return options_.max_residual * torch::tanh(output_(h));  // B x 1 x H x W
}

torch::Tensor FullResolutionRefinementImpl::forward(const torch::Tensor& left, const torch::Tensor& right,
                                                    const torch::Tensor& disparity) {
  return disparity + residual(refinement_features(left, right, disparity, options_.max_offset));
}

}  // namespace mlg_stereo
