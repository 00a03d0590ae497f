// `mlg_stereo train`'s data: the sample sources of its options, libtorch only without OpenCV.
#include "train_data.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <utility>
#include <vector>

#include "mlg_stereo/training/scene_generator.hpp"
#ifdef MLG_STEREO_HAVE_OPENCV
#include "mlg_stereo/data/dataset_samples.hpp"
#include "mlg_stereo/data/texture_bank_loader.hpp"
#endif

namespace mlg_stereo::train_cli {
namespace {

namespace fs = std::filesystem;

// Where ROOT lies in KIND:ROOT, or with `range` KIND:ROOT[@A..B] (as the sample sources split them):
// {begin, end}; {npos, npos} when malformed (the sample source says so).
std::pair<size_t, size_t> root_span(const std::string& spec, bool range) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos) return {std::string::npos, std::string::npos};
  auto end = spec.size();
  if (range) {
    const auto at = spec.rfind('@');
    if (at != std::string::npos && at > colon) end = at;
  }
  return {colon + 1, end};
}

std::string spec_root(const std::string& spec, bool range) {
  const auto [begin, end] = root_span(spec, range);
  return begin == std::string::npos ? std::string() : spec.substr(begin, end - begin);
}

// The spec with `change` applied to its ROOT.
std::string map_spec_root(const std::string& spec, bool range, std::string (*change)(const std::string&)) {
  const auto [begin, end] = root_span(spec, range);
  if (begin == std::string::npos) return spec;
  return spec.substr(0, begin) + change(spec.substr(begin, end - begin)) + spec.substr(end);
}

// The options' folders passed through `change`: texture folders, dataset and unlabelled roots, the teacher.
void map_paths(TrainerOptions& o, std::string (*change)(const std::string&)) {
  for (auto& folder : o.scene_textures) folder = change(folder);
  for (auto& spec : o.datasets) spec = map_spec_root(spec, false, change);
  for (auto& spec : o.unlabelled) spec = map_spec_root(spec, true, change);
  if (!o.teacher.empty()) o.teacher = change(o.teacher);
}

bool inside(const fs::path& p, const fs::path& dir) {
  const fs::path relative = p.lexically_relative(dir);
  return !relative.empty() && *relative.begin() != "..";
}

}  // namespace

std::string portable_path(const std::string& path) {
  fs::path p(path);
  if (!p.is_absolute()) return path;
  p = p.lexically_normal();
  if (p.filename().empty() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();  // "dir/" -> "dir"
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  if (!ec && inside(p, cwd)) return p.lexically_relative(cwd).string();
  const char* home = std::getenv("HOME");
  if (home && *home && inside(p, fs::path(home).lexically_normal())) {
    return "~/" + p.lexically_relative(fs::path(home).lexically_normal()).string();
  }
  return p.string();
}

std::string expand_home(const std::string& path) {
  const char* home = std::getenv("HOME");
  if (path.rfind("~/", 0) != 0 || !home || !*home) return path;
  return (fs::path(home) / path.substr(2)).string();
}

void make_paths_portable(TrainerOptions& o) { map_paths(o, portable_path); }

TrainerOptions with_home_expanded(TrainerOptions o) {
  map_paths(o, expand_home);
  return o;
}

std::string describe_data(const SampleSource& source, const TrainerOptions& recorded) {
  const TrainerOptions expanded = with_home_expanded(recorded);
  // Each folder as expanded (what the sources name) and as recorded, longest first: one may begin another.
  std::vector<std::pair<std::string, std::string>> folders;
  for (size_t i = 0; i < recorded.scene_textures.size(); ++i) {
    folders.emplace_back(expanded.scene_textures[i], recorded.scene_textures[i]);
  }
  for (size_t i = 0; i < recorded.datasets.size(); ++i) {
    folders.emplace_back(spec_root(expanded.datasets[i], false), spec_root(recorded.datasets[i], false));
  }
  for (size_t i = 0; i < recorded.unlabelled.size(); ++i) {
    folders.emplace_back(spec_root(expanded.unlabelled[i], true), spec_root(recorded.unlabelled[i], true));
  }
  std::sort(folders.begin(), folders.end(),
            [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
  std::string text = source.describe();
  for (const auto& [long_form, short_form] : folders) {
    if (long_form.empty() || long_form == short_form) continue;
    for (auto at = text.find(long_form); at != std::string::npos; at = text.find(long_form, at + short_form.size())) {
      text.replace(at, long_form.size(), short_form);
    }
  }
  return text;
}

std::shared_ptr<const SampleSource> make_data(const TrainerOptions& recorded) {
  const TrainerOptions o = with_home_expanded(recorded);
  SceneGeneratorOptions scene;
  scene.height = o.scene_height;
  scene.width = o.scene_width;
  scene.min_disparity = o.scene_min_disparity;
  scene.max_disparity = o.scene_max_disparity;
  if (o.scene_realistic) scene = realistic_scene_options(scene);
  if (!o.scene_textures.empty()) {
#ifdef MLG_STEREO_HAVE_OPENCV
    scene.photos = std::make_shared<const TextureBank>(load_texture_bank(o.scene_textures));
#else
    throw std::runtime_error("--textures: this build has no OpenCV to read image files");
#endif
  }
  std::vector<std::shared_ptr<const SampleSource>> sources{std::make_shared<GeneratedSamples>(scene, o.seed)};
  for (const auto& spec : o.datasets) {
#ifdef MLG_STEREO_HAVE_OPENCV
    sources.push_back(std::make_shared<DatasetSamples>(DatasetSamples::from_spec(spec, o.seed)));
#else
    throw std::runtime_error("--dataset " + spec + ": this build has no OpenCV to read dataset files");
#endif
  }
  if (!o.unlabelled.empty()) {
#ifdef MLG_STEREO_HAVE_OPENCV
    sources.push_back(std::make_shared<UnlabelledSamples>(o.unlabelled, o.seed));
#else
    throw std::runtime_error("--unlabelled: this build has no OpenCV to read image files");
#endif
  }
  return sources.size() == 1 ? sources.front() : std::make_shared<MixedSamples>(sources);
}

}  // namespace mlg_stereo::train_cli
