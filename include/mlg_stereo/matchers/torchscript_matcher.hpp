// Any TorchScript stereo network (scripted or traced and saved with torch.jit.save) behind StereoMatcher.
#pragma once

#include <memory>

#include "mlg_stereo/matchers/stereo_matcher.hpp"

namespace mlg_stereo {

// The module's forward(left, right) takes two float tensors 1x3xHxW, RGB, values 0..255 (cast to the
// precision's dtype, on spec.device) and returns one tensor of shape 1x1xHxW, 1xHxW or HxW: left-view
// disparity in input pixels. spec.model is the .pt file; spec.device cpu | cuda | cuda:N; spec.precision
// fp32 | fp16 | bf16 (the module is converted to that dtype); spec.num_threads > 0 sets torch's intra-op
// thread count (process-wide). Throws std::runtime_error naming the file when it is missing or not a
// loadable TorchScript archive, or naming the device when it is unavailable. match() throws
// std::runtime_error when the module fails or returns anything other than such a tensor.
std::unique_ptr<StereoMatcher> create_torchscript_matcher(const MatcherSpec& spec);

}  // namespace mlg_stereo
