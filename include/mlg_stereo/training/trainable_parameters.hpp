// Which parameters train (architecture.md 6 and assumption 8): the DINOv2 backbone keeps its patch embedding,
// tokens, position table and early blocks frozen, and trains its LayerNorms and its last blocks; everything
// after the backbone trains. BatchNorm layers are frozen (IGEV's freeze_bn: running statistics fixed).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/mlg_stereo_model.hpp"

namespace mlg_stereo {

// trainable_backbone_blocks: the last N ViT blocks train; N >= depth trains the whole backbone (from-scratch
// training, e.g. `tiny`), N < 0 takes the configuration's trainable_last_blocks. Sets requires_grad on every
// parameter and returns the trainable ones by name, in the module's order.
std::vector<std::pair<std::string, torch::Tensor>> set_trainable_parameters(MlgStereo& model,
                                                                             int64_t trainable_backbone_blocks);

// Puts every BatchNorm module in eval mode (call after model->train()). Returns how many it froze.
int64_t freeze_batchnorm(torch::nn::Module& model);

}  // namespace mlg_stereo
