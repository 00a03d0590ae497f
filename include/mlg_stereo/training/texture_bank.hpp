// Photographs used as surface textures by the scene generator. libtorch only: the images are loaded
// elsewhere (data/texture_bank_loader.hpp reads a folder with OpenCV) and handed over as tensors.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

namespace mlg_stereo {

struct TextureBank {
  // [3, H, W] uint8 RGB on the CPU, each side >= 16 px. Read-only once built: generator threads share it.
  std::vector<torch::Tensor> images;
  std::string source;  // where the images came from, for logs
};

}  // namespace mlg_stereo
