#include "mlg_stereo/network/global_cost_volume.hpp"

#include <algorithm>

namespace mlg_stereo {

GlobalCostVolumeImpl::GlobalCostVolumeImpl(const ModelConfig& config) {
  patch_embedding = register_module("patch_embedding", GapcPatchEmbedding(config));
  latent_encoder = register_module("latent_encoder", LatentCrossAttention(config));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int64_t i = 0; i < config.num_bab; ++i) blocks->push_back(BidirectionalAttentionBlock(config));
}

torch::Tensor GlobalCostVolumeImpl::compress(const torch::Tensor& gapc, int64_t chunk_pixels) {
  TORCH_CHECK(gapc.dim() == 5, "GlobalCostVolume: GAPC must be B x G x W x H x W, got ", gapc.sizes());
  TORCH_CHECK(chunk_pixels > 0, "GlobalCostVolume: chunk_pixels must be positive, got ", chunk_pixels);
  const auto b = gapc.size(0), g = gapc.size(1), z = gapc.size(2), pixels = gapc.size(3) * gapc.size(4);
  std::vector<torch::Tensor> parts;
  for (int64_t i = 0; i < b; ++i) {
    auto rows = gapc[i].reshape({g, z, pixels});  // a view: within one batch element pixels have stride 1
    for (int64_t start = 0; start < pixels; start += chunk_pixels) {
      auto columns = rows.narrow(2, start, std::min(chunk_pixels, pixels - start));        // G x Z x n
      parts.push_back(latent_encoder->forward(patch_embedding->forward_columns(columns)));  // n x L x C
    }
  }
  return torch::cat(parts, 0);
}

torch::Tensor GlobalCostVolumeImpl::forward(const torch::Tensor& gapc, const torch::Tensor& left_quarter,
                                            int64_t chunk_pixels) {
  TORCH_CHECK(left_quarter.dim() == 4 && left_quarter.size(0) == gapc.size(0) &&
                  left_quarter.size(2) == gapc.size(3) && left_quarter.size(3) == gapc.size(4),
              "GlobalCostVolume: left features ", left_quarter.sizes(), " do not match GAPC ", gapc.sizes());
  const auto s0 = compress(gapc, chunk_pixels);
  const auto feature = left_quarter.permute({0, 2, 3, 1});  // B x H x W x dim, as the context projections want
  auto s = s0;
  for (const auto& block : *blocks) s = block->as<BidirectionalAttentionBlock>()->forward(s, feature);
  return s + s0;
}

}  // namespace mlg_stereo
