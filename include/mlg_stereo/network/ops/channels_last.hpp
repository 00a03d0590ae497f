// CPU inference: the 2-D convolutions' weights in channels-last memory order. oneDNN then runs those
// convolutions on NHWC data without reordering to its blocked layout and back on every call (measured at
// 640x480: a 64-channel 3x3 convolution 5-7x faster), and their outputs, channels-last too, carry the order
// through the element-wise operations to the next convolution. The values are unchanged; operators that
// need the default order (the package's own kernels, views) make a contiguous copy themselves.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// Every 4-D parameter of `module` and its submodules, in place (inference only: no gradients kept).
void convolutions_to_channels_last(torch::nn::Module& module);

}  // namespace mlg_stereo
