// One way to split a list given on a command line or in an environment variable ("a,b", "dir1:dir2").
#pragma once

#include <string>
#include <vector>

namespace mlg_stereo {

// The items between separators, empty ones dropped ("a,,b," -> {"a", "b"}).
std::vector<std::string> split_list(const std::string& text, char separator);

}  // namespace mlg_stereo
