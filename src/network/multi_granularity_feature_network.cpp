#include "mlg_stereo/network/multi_granularity_feature_network.hpp"

#include <cmath>

#include "mlg_stereo/network/window_partition.hpp"

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace mlg_stereo {
namespace {

// Resample to a 14-pixel-per-token lattice of rows x cols tokens (2.1: the 14/16 pre-resize).
torch::Tensor to_token_lattice(const torch::Tensor& image, int64_t rows, int64_t cols, int64_t patch) {
  return F::interpolate(image, F::InterpolateFuncOptions()
                                   .size(std::vector<int64_t>{rows * patch, cols * patch})
                                   .mode(torch::kBilinear)
                                   .align_corners(false));
}

}  // namespace

MultiGranularityFeatureNetworkImpl::MultiGranularityFeatureNetworkImpl(const ModelConfig& c) : config_(c) {
  backbone = register_module("backbone", VisionTransformer(c.vit));
  fusion = register_module("fusion", FeatureFusionNetwork(c.vit.dim, c.fusion_dim));
  image_heads = register_module("image_heads", nn::ModuleList());
  for (int i = 0; i < 4; ++i) image_heads->push_back(ImageHead(c.fusion_dim, c.feature_dim));
  context_heads = register_module("context_heads", nn::ModuleList());
  for (int i = 0; i < 3; ++i) context_heads->push_back(ContextHead(c.fusion_dim, c.hidden_dim));
  stem = register_module("stem", Stem());
  if (c.stem4_channels > 0) quarter_stem = register_module("quarter_stem", QuarterStem(c.stem4_channels, c.feature_dim));
}

std::array<torch::Tensor, 4> MultiGranularityFeatureNetworkImpl::encode_full_image(const torch::Tensor& image0) {
  const auto p = config_.vit.patch_size;
  const auto rows = image0.size(2) / p, cols = image0.size(3) / p;
  const std::vector<int64_t> blocks(config_.vit.full_image_blocks.begin(), config_.vit.full_image_blocks.end());
  const auto cap = config_.full_image_max_tokens;
  std::vector<torch::Tensor> levels;
  if (cap > 0 && rows * cols > cap) {
    // Optional cap (2.5): encode a smaller image and resize the four levels back to the 1/16 grid.
    const double s = std::sqrt(static_cast<double>(cap) / static_cast<double>(rows * cols));
    const auto r = std::max<int64_t>(1, static_cast<int64_t>(rows * s)), c = std::max<int64_t>(1, static_cast<int64_t>(cols * s));
    levels = backbone->forward_features(to_token_lattice(image0, r, c, p), blocks);
    for (auto& l : levels) {
      l = F::interpolate(l, F::InterpolateFuncOptions().size(std::vector<int64_t>{rows, cols})
                                .mode(torch::kBilinear).align_corners(false));
    }
  } else {
    levels = backbone->forward_features(image0, blocks);
  }
  return {{levels[0], levels[1], levels[2], levels[3]}};
}

VitFeatures MultiGranularityFeatureNetworkImpl::encode(const torch::Tensor& images, StageTimer* timer) {
  const auto p = config_.vit.patch_size, h = images.size(2), w = images.size(3);
  auto image0 = to_token_lattice(images, h / 16, w / 16, p);  // tokens on the exact 1/16 grid
  auto image1 = to_token_lattice(images, h / 32, w / 32, p);  // and on the 1/32 grid
  const auto full = make_window_layout(h / 16, w / 16, config_.window_tokens, config_.full_window_stride, p);
  const auto half = make_window_layout(h / 32, w / 32, config_.window_tokens, config_.half_window_stride, p);
  // One backbone pass over all windows of both views and both granularities.
  auto windows = torch::cat({split_windows(image0, full), split_windows(image1, half)}, 0);
  auto outs = backbone->forward_features(windows, {config_.vit.middle_block, config_.vit.last_block});
  const auto n_full = images.size(0) * full.count();
  VitFeatures f;
  f.window_middle = merge_windows(outs[0].slice(0, 0, n_full), full);
  f.window_last = merge_windows(outs[1].slice(0, 0, n_full), full);
  f.half_middle = merge_windows(outs[0].slice(0, n_full), half);
  f.half_last = merge_windows(outs[1].slice(0, n_full), half);
  mark_stage(timer, "backbone_windows");
  f.full_image = encode_full_image(image0);
  mark_stage(timer, "backbone_full_image");
  return f;
}

MgfnOutput MultiGranularityFeatureNetworkImpl::forward(const torch::Tensor& left_vit, const torch::Tensor& right_vit,
                                                       const torch::Tensor& left_cnn, const torch::Tensor& right_cnn,
                                                       StageTimer* timer) {
  const auto b = left_vit.size(0);
  TORCH_CHECK(left_vit.size(2) % 32 == 0 && left_vit.size(3) % 32 == 0,
              "MGFN: input must be padded to multiples of 32, got ", left_vit.sizes());
  auto pyramid = fusion->forward(encode(torch::cat({left_vit, right_vit}, 0), timer));  // 2B x Df x H/s x W/s
  MgfnOutput out;
  for (int i = 0; i < 4; ++i) {
    auto f = image_heads[i]->as<ImageHeadImpl>()->forward(pyramid[i]);
    out.left.push_back(f.slice(0, 0, b));
    out.right.push_back(f.slice(0, b));
  }
  for (int i = 0; i < 3; ++i) {
    out.context.push_back(context_heads[i]->as<ContextHeadImpl>()->forward(pyramid[i].slice(0, 0, b)));
  }
  if (quarter_stem) {
    auto stems = stem->forward(torch::cat({left_cnn, right_cnn}, 0));  // 2B x 32 x H/2 x W/2
    out.stem2x = stems.slice(0, 0, b);
    out.left[0] = quarter_stem->forward(out.left[0], out.stem2x);
    out.right[0] = quarter_stem->forward(out.right[0], stems.slice(0, b));
  } else {
    out.stem2x = stem->forward(left_cnn);
  }
  mark_stage(timer, "fusion_and_heads");
  return out;
}

}  // namespace mlg_stereo
