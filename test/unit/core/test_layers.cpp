// The layers the design promises, read from the sources: the ROS layer sees the matcher interface only, never
// libtorch or the network, through any chain of the project's own headers.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
const fs::path kSource = MLG_SOURCE_DIR;

// The first file reached from `start` through `#include "mlg_stereo/..."` (resolved under include/, or beside
// the file) that includes a torch or network header itself, as "chain: header"; "" when none does.
std::string torch_reached_from(const fs::path& start) {
  static const std::regex include_line(R"(^\s*#\s*include\s*([<"])([^>"]+)[>"])");
  static const std::regex forbidden(R"(^(torch/|ATen/|c10/|mlg_stereo/network/|mlg_stereo/model/))");
  std::vector<std::pair<fs::path, std::string>> todo{{start, start.filename().string()}};
  std::set<fs::path> seen;
  while (!todo.empty()) {
    const auto [file, chain] = todo.back();
    todo.pop_back();
    if (!seen.insert(fs::weakly_canonical(file)).second) continue;
    std::ifstream in(file);
    for (std::string line; std::getline(in, line);) {
      std::smatch m;
      if (!std::regex_search(line, m, include_line)) continue;
      const std::string header = m[2];
      if (std::regex_search(header, forbidden)) return chain + ": " + header;
      if (m[1] != "\"") continue;
      for (const fs::path& candidate : {kSource / "include" / header, file.parent_path() / header}) {
        if (fs::is_regular_file(candidate)) {
          todo.emplace_back(candidate, chain + " -> " + header);
          break;
        }
      }
    }
  }
  return "";
}

std::vector<fs::path> files_under(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file() && (e.path().extension() == ".cpp" || e.path().extension() == ".hpp")) out.push_back(e.path());
  }
  return out;
}

TEST(Layers, TheRosLayerIncludesNoTorchOrNetworkHeaderThroughAnyChain) {
  std::vector<fs::path> ros;
  for (const char* dir : {"src/ros", "include/mlg_stereo/ros", "src/nodes"}) {
    const auto files = files_under(kSource / dir);
    ros.insert(ros.end(), files.begin(), files.end());
  }
  ASSERT_GT(ros.size(), 20u) << "the ROS layer's files were not found under " << kSource;
  for (const auto& file : ros) EXPECT_EQ(torch_reached_from(file), "") << file;
}

// The check sees what it must: the learned refinement's header reaches libtorch through the network's.
TEST(Layers, TheCheckFindsTorchWhereItIsIncluded) {
  const auto found = torch_reached_from(kSource / "include/mlg_stereo/matchers/learned_refinement.hpp");
  EXPECT_NE(found.find("mlg_stereo/network/full_resolution_refinement.hpp"), std::string::npos) << found;
  EXPECT_EQ(torch_reached_from(kSource / "include/mlg_stereo/matchers/stereo_matcher.hpp"), "");
}

}  // namespace
