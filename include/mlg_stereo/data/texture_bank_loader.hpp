// Builds the scene generator's photo texture bank from image folders (OpenCV decodes them).
#pragma once

#include <string>
#include <vector>

#include "mlg_stereo/training/texture_bank.hpp"

namespace mlg_stereo {

struct TextureBankOptions {
  int max_side = 320;         // larger images are reduced (area interpolation) to bound memory
  int min_side = 32;          // images (after reduction) with a shorter side are skipped
  double min_contrast = 6.0;  // grey standard deviation; flatter images are skipped (masks, solid fills)
  size_t max_images = 8000;
};

// Every .jpg/.jpeg/.png/.webp under the folders (recursively, in sorted order so a bank is reproducible),
// except names that mark non-colour maps (normal, bump, gloss, glow, height, specular, luma, mask). Files that
// fail to decode are skipped. Throws std::runtime_error naming the folder when it is missing or yields no
// image.
TextureBank load_texture_bank(const std::vector<std::string>& folders, const TextureBankOptions& options = {});

}  // namespace mlg_stereo
