#include "mlg_stereo/network/bidirectional_attention_block.hpp"

namespace mlg_stereo {

BidirectionalAttentionBlockImpl::BidirectionalAttentionBlockImpl(const ModelConfig& config) {
  disparity_attention = register_module("disparity_attention", DisparityAttention(config));
  local_attention = register_module("local_attention", LocallyGroupedAttention(config));
  global_attention = register_module("global_attention", GlobalSubsampledAttention(config));
}

torch::Tensor BidirectionalAttentionBlockImpl::forward(const torch::Tensor& s, const torch::Tensor& feature) {
  const auto b = feature.size(0), h = feature.size(1), w = feature.size(2), l = s.size(1), c = s.size(2);
  TORCH_CHECK(s.size(0) == b * h * w, "BidirectionalAttentionBlock: ", s.size(0), " pixels for a ", b, " x ", h,
              " x ", w, " feature map");
  auto x = disparity_attention->forward(s);
  // Spatial attention runs per latent slot: B x L x H x W x C.
  x = x.view({b, h, w, l, c}).permute({0, 3, 1, 2, 4}).contiguous();
  x = global_attention->forward(local_attention->forward(x, feature), feature);
  return x.permute({0, 2, 3, 1, 4}).reshape({b * h * w, l, c});
}

}  // namespace mlg_stereo
