#include "mlg_stereo/common/share_paths.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "mlg_stereo/common/split_list.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;

// The file this function was loaded from: a shared library's own path, else the executable's.
fs::path this_binary() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&this_binary), &info) != 0 && info.dli_fname != nullptr) {
    const fs::path lib = info.dli_fname;
    // For the main program dladdr may give argv[0] as typed; /proc/self/exe is then the reliable path.
    if (lib.is_absolute() && !(exe.empty() == false && fs::equivalent(lib, exe, ec))) return fs::canonical(lib, ec);
  }
  return exe.empty() ? exe : fs::canonical(exe, ec);
}

bool inside(const fs::path& path, const fs::path& folder) {
  std::error_code ec;
  const fs::path f = fs::canonical(folder, ec);
  if (ec || f.empty()) return false;
  const auto rel = path.lexically_relative(f);
  return !rel.empty() && *rel.begin() != "..";
}

void add_if_dir(std::vector<std::string>& dirs, const fs::path& dir) {
  std::error_code ec;
  if (fs::is_directory(dir, ec)) dirs.push_back(fs::weakly_canonical(dir, ec).string());
}

}  // namespace

std::vector<std::string> share_directories() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("MLG_STEREO_SHARE_DIR")) {
    for (auto& d : split_list(env, ':')) dirs.push_back(d);
  }
  const fs::path binary = this_binary();
  if (!binary.empty()) {
    const fs::path dir = binary.parent_path();
    add_if_dir(dirs, dir.parent_path() / "share" / "mlg_stereo");                // <prefix>/bin, <prefix>/lib
    add_if_dir(dirs, dir.parent_path().parent_path() / "share" / "mlg_stereo");  // <prefix>/lib/mlg_stereo
  }
#if defined(MLG_SOURCE_DIR_FOR_DATA) && defined(MLG_BUILD_DIR_FOR_DATA)
  if (!binary.empty() && inside(binary, MLG_BUILD_DIR_FOR_DATA)) add_if_dir(dirs, MLG_SOURCE_DIR_FOR_DATA);
#endif
  return dirs;
}

std::string find_default_model(std::string* searched) { return find_shipped_model(kDefaultModelFile, searched); }

std::string find_shipped_model(const std::string& file, std::string* searched) {
  for (const std::string& dir : share_directories()) {
    const auto candidate = std::filesystem::path(dir) / "models" / file;
    if (searched) *searched += (searched->empty() ? "" : ", ") + candidate.string();
    std::error_code ec;
    if (std::filesystem::is_regular_file(candidate, ec)) return candidate.string();
  }
  return "";
}

std::string require_default_model() {
  std::string searched;
  const auto path = find_default_model(&searched);
  if (path.empty()) {
    // No candidate at all means no share folder: say where one is looked for.
    const std::string where = searched.empty() ? "no share folder: neither $MLG_STEREO_SHARE_DIR nor "
                                                 "share/mlg_stereo beside this binary's folder exists"
                                               : "looked for " + searched;
    throw std::runtime_error("the default model file " + std::string(kDefaultModelFile) + " is missing (" + where +
                             "): pass a model file (--model, or the node's model parameter), or a configuration "
                             "name for random weights");
  }
  return path;
}

}  // namespace mlg_stereo
