#include "mlg_stereo/network/vision_transformer.hpp"

#include <algorithm>

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace mlg_stereo {

VisionTransformerImpl::VisionTransformerImpl(const VitConfig& c) : config_(c) {
  const auto grid = c.pos_grid * c.pos_grid;
  cls_token = register_parameter("cls_token", torch::randn({1, 1, c.dim}) * 1e-6);
  pos_embed = register_parameter("pos_embed", torch::randn({1, 1 + grid, c.dim}) * 0.02);
  mask_token = register_parameter("mask_token", torch::zeros({1, c.dim}));
  if (c.num_registers > 0) {
    register_tokens = register_parameter("register_tokens", torch::randn({1, c.num_registers, c.dim}) * 1e-6);
  }
  patch_embed = register_module("patch_embed", Dinov2PatchEmbed(c.patch_size, c.dim));
  blocks = register_module("blocks", nn::ModuleList());
  for (int64_t i = 0; i < c.depth; ++i) blocks->push_back(Dinov2Block(c));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({c.dim}).eps(1e-6)));
}

torch::Tensor VisionTransformerImpl::interpolate_grid(int64_t rows, int64_t cols) {
  const auto m = config_.pos_grid, d = config_.dim;
  auto table = pos_embed.to(torch::kFloat32);
  auto cls = table.slice(1, 0, 1);
  if (rows == m && cols == m) return table;  // official DINOv2 returns the stored table unchanged
  auto grid = table.slice(1, 1).reshape({1, m, m, d}).permute({0, 3, 1, 2});  // 1 x D x m x m
  auto opts = F::InterpolateFuncOptions().mode(torch::kBicubic).align_corners(false);
  if (config_.num_registers > 0) {
    // _reg4 checkpoints: size-based, antialiased (interpolate_offset 0, interpolate_antialias true).
    opts.size(std::vector<int64_t>{rows, cols}).antialias(config_.registers_antialias);
  } else {
    // The official "interpolate_offset" of 0.1: scale factors, not sizes, decide the sampling positions.
    opts.scale_factor(std::vector<double>{(rows + 0.1) / m, (cols + 0.1) / m}).recompute_scale_factor(false);
  }
  auto resized = F::interpolate(grid, opts);  // 1 x D x rows x cols
  TORCH_CHECK(resized.size(2) == rows && resized.size(3) == cols, "position embedding resized to ",
              resized.sizes(), " instead of ", rows, "x", cols);
  return torch::cat({cls, resized.permute({0, 2, 3, 1}).reshape({1, rows * cols, d})}, 1);
}

torch::Tensor VisionTransformerImpl::position_embedding(int64_t rows, int64_t cols) {
  if (pos_embed.requires_grad() && is_training()) return interpolate_grid(rows, cols).to(pos_embed.dtype());
  return positions_.get({rows, cols}, pos_embed.options(),
                        [&] { return interpolate_grid(rows, cols).to(pos_embed.dtype()); });
}

void VisionTransformerImpl::clear_cache() { positions_.clear(); }

torch::Tensor VisionTransformerImpl::embed(const torch::Tensor& images) {
  const auto n = images.size(0), p = config_.patch_size;
  const auto rows = images.size(2) / p, cols = images.size(3) / p;
  auto tokens = patch_embed->forward(images);                         // N x hw x D
  tokens = torch::cat({cls_token.expand({n, 1, config_.dim}), tokens}, 1);
  tokens = tokens + position_embedding(rows, cols);                   // N x (1 + hw) x D
  if (config_.num_registers > 0) {
    // Registers go after CLS and after the position embedding, so they receive none.
    auto regs = register_tokens.expand({n, config_.num_registers, config_.dim});
    tokens = torch::cat({tokens.slice(1, 0, 1), regs, tokens.slice(1, 1)}, 1);
  }
  return tokens;
}

std::vector<torch::Tensor> VisionTransformerImpl::forward_features(const torch::Tensor& images,
                                                                    const std::vector<int64_t>& wanted) {
  const auto p = config_.patch_size;
  TORCH_CHECK(images.dim() == 4 && images.size(1) == 3 && images.size(2) % p == 0 && images.size(3) % p == 0,
              "vision transformer: expected N x 3 x h x w with h, w multiples of ", p, ", got ", images.sizes());
  const auto rows = images.size(2) / p, cols = images.size(3) / p, prefix = 1 + config_.num_registers;
  const auto last = *std::max_element(wanted.begin(), wanted.end());
  TORCH_CHECK(last < config_.depth, "vision transformer: block ", last, " requested of ", config_.depth);
  auto x = embed(images);
  std::vector<torch::Tensor> out(wanted.size());
  for (int64_t i = 0; i <= last; ++i) {
    x = blocks[i]->as<Dinov2BlockImpl>()->forward(x);
    for (size_t j = 0; j < wanted.size(); ++j) {
      if (wanted[j] != i) continue;
      auto normed = norm->forward(x.slice(1, prefix));                        // N x hw x D
      out[j] = normed.transpose(1, 2).reshape({x.size(0), config_.dim, rows, cols});
    }
  }
  return out;
}

}  // namespace mlg_stereo
