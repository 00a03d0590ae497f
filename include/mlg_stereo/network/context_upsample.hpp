// IGEV's spatial upsampling: each full-resolution pixel is a learned convex combination of the 3x3
// neighbourhood of its low-resolution parent.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// disparity: B x 1 x h x w, already multiplied by the scale factor (values in full-resolution pixels);
// weights: B x 9 x (f*h) x (f*w), softmax-normalised over dim 1. Returns B x 1 x (f*h) x (f*w).
torch::Tensor context_upsample(const torch::Tensor& disparity, const torch::Tensor& weights);

}  // namespace mlg_stereo
