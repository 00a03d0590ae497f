// The MLG-Stereo network behind the StereoMatcher interface.
#pragma once

#include <memory>

#include "mlg_stereo/matchers/stereo_matcher.hpp"

namespace mlg_stereo {

// spec.model: a .safetensors file written by this project (configuration in its metadata); when empty,
// spec.config names a configuration that runs with random weights (a warning says so). Throws
// std::runtime_error naming the file when it is missing or broken.
std::unique_ptr<StereoMatcher> create_mlg_matcher(const MatcherSpec& spec);

}  // namespace mlg_stereo
