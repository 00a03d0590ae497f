#include "mlg_stereo/training/trainable_parameters.hpp"

#include <string>

namespace mlg_stereo {
namespace {

constexpr const char* kBackbone = "feature_network.backbone.";

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

// Relative backbone key -> trains? Norms always; "blocks.K." when K >= first_trainable.
bool backbone_key_trains(const std::string& key, int64_t first_trainable) {
  if (key.find("norm") != std::string::npos) return true;
  if (!starts_with(key, "blocks.")) return first_trainable <= 0;  // patch_embed, tokens, pos_embed
  const auto block = std::stoll(key.substr(7, key.find('.', 7) - 7));
  return block >= first_trainable;
}

}  // namespace

std::vector<std::pair<std::string, torch::Tensor>> set_trainable_parameters(MlgStereo& model,
                                                                             int64_t trainable_backbone_blocks) {
  const auto depth = model->config().vit.depth;
  const auto n = trainable_backbone_blocks < 0 ? model->config().trainable_last_blocks : trainable_backbone_blocks;
  const auto first_trainable = std::max<int64_t>(0, depth - n);
  std::vector<std::pair<std::string, torch::Tensor>> trainable;
  for (auto& item : model->named_parameters(/*recurse=*/true)) {
    const auto& name = item.key();
    const bool trains =
        !starts_with(name, kBackbone) || backbone_key_trains(name.substr(std::string(kBackbone).size()), first_trainable);
    item.value().set_requires_grad(trains);
    if (trains) trainable.emplace_back(name, item.value());
  }
  return trainable;
}

int64_t freeze_batchnorm(torch::nn::Module& model) {
  int64_t frozen = 0;
  for (auto& m : model.modules(/*include_self=*/true)) {
    if (m->as<torch::nn::BatchNorm2d>() || m->as<torch::nn::BatchNorm3d>() || m->as<torch::nn::BatchNorm1d>()) {
      m->eval();
      ++frozen;
    }
  }
  return frozen;
}

}  // namespace mlg_stereo
