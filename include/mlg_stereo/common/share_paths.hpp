// Where the package's data (config/, models/) is found at run time. No compiled-in path of a checkout is
// used by an installed or moved package: the folders are found from where the running binary lies.
#pragma once

#include <string>
#include <vector>

namespace mlg_stereo {

// In this order, each only when it exists:
//  1. MLG_STEREO_SHARE_DIR (colon-separated folders), for models kept elsewhere;
//  2. the share folder beside the binary holding this code (the executable, or the shared library it is
//     linked into, such as the nodelet): <prefix>/share/mlg_stereo for <prefix>/bin/x, <prefix>/lib/x.so and
//     <prefix>/lib/mlg_stereo/x (catkin's folder for rosrun);
//  3. the source tree, only while that binary lies inside this build's own folder (a developer's build).
std::vector<std::string> share_directories();

// The shipped model files (models/ beside the configurations): the default (what an empty model path means) and
// the one distilled for a live camera's settings (matchers/stereo_stream.hpp live_camera), which
// stereo_depth.launch and `mlg_stereo stream` run.
constexpr const char* kDefaultModelFile = "mlg_stereo_default.safetensors";
constexpr const char* kLiveModelFile = "mlg_stereo_live.safetensors";

// models/FILE in the first share folder that has one (the folders searched for configurations, in the same
// order); empty when none does. `searched` receives the candidates tried.
std::string find_shipped_model(const std::string& file, std::string* searched = nullptr);
// find_shipped_model(kDefaultModelFile).
std::string find_default_model(std::string* searched = nullptr);
// The same, or std::runtime_error listing the places searched and what to pass instead.
std::string require_default_model();

}  // namespace mlg_stereo
