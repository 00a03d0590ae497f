// Baseline JPEG compression and decompression in libtorch (no codec library): YCbCr, 4:2:0 chroma, 8x8 DCT,
// the standard quantisation tables scaled by quality as libjpeg does. Training images then carry the blocking
// and ringing that compressed image transports (image_transport's compressed, rosbag JPEG frames) deliver.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// rgb: [3, H, W] float in [0, 255]; quality 1..100 (libjpeg's scale). Returns [3, H, W] float, integer values
// in [0, 255], as a decoder would give. Throws std::invalid_argument on another shape or quality.
torch::Tensor jpeg_round_trip(const torch::Tensor& rgb, int quality);

}  // namespace mlg_stereo
