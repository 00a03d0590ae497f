// Temporary until the network lands: the mlg backend reports that it is not available yet.
#include "mlg_stereo/matchers/mlg_matcher.hpp"

#include <stdexcept>

namespace mlg_stereo {

std::unique_ptr<StereoMatcher> create_mlg_matcher(const MatcherSpec&) {
  throw std::runtime_error("mlg backend: not built yet");
}

}  // namespace mlg_stereo
