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

}  // namespace mlg_stereo
