// create_matcher(): the one place that maps a backend name to its implementation.
#include <stdexcept>
#include <utility>

#include "mlg_stereo/matchers/mlg_matcher.hpp"
#include "mlg_stereo/matchers/sgbm_matcher.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/matchers/torchscript_matcher.hpp"
#include "mlg_stereo/common/share_paths.hpp"

namespace mlg_stereo {

const std::vector<std::string>& matcher_backends() {
  static const std::vector<std::string> names{"mlg", "sgbm", "torchscript"};
  return names;
}

std::string matcher_backends_text() {
  std::string text;
  for (const auto& n : matcher_backends()) text += (text.empty() ? "" : ", ") + n;
  return text;
}

std::unique_ptr<StereoMatcher> create_matcher(const MatcherSpec& spec) {
  // Every backend may run SGBM (itself or for the fusion): an unknown preset fails at start.
  const std::pair<const char*, std::string> presets[] = {{"sgbm_preset", spec.sgbm_preset},
                                                         {"fusion_sgbm_preset", spec.fusion_sgbm_preset}};
  for (const auto& [name, value] : presets) {
    try {
      sgbm_preset(value);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string(name) + ": " + e.what());
    }
  }
  if (spec.backend == "mlg") return create_mlg_matcher(spec);
  if (spec.backend == "sgbm") return create_sgbm_matcher(spec);
  if (spec.backend == "torchscript") return create_torchscript_matcher(spec);
  throw std::runtime_error("unknown matcher backend '" + spec.backend + "' (allowed: " + matcher_backends_text() + ")");
}


}  // namespace mlg_stereo
