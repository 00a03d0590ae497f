// `mlg_stereo train`'s data: the sample sources of its options, libtorch only without OpenCV.
#include "train_data.hpp"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "mlg_stereo/training/scene_generator.hpp"
#ifdef MLG_STEREO_HAVE_OPENCV
#include "mlg_stereo/data/dataset_samples.hpp"
#include "mlg_stereo/data/texture_bank_loader.hpp"
#endif

namespace mlg_stereo::train_cli {
namespace {

namespace fs = std::filesystem;

// KIND:ROOT, or with `range` KIND:ROOT[@A..B] (as the sample sources split them), with `change` applied to ROOT.
std::string map_spec_root(const std::string& spec, bool range, std::string (*change)(const std::string&)) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos) return spec;  // malformed: the sample source says so
  auto end = spec.size();
  if (range) {
    const auto at = spec.rfind('@');
    if (at != std::string::npos && at > colon) end = at;
  }
  return spec.substr(0, colon + 1) + change(spec.substr(colon + 1, end - colon - 1)) + spec.substr(end);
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
    TextureBank bank = load_texture_bank(o.scene_textures);
    // The logs and the summary name each folder as the run records it ("~/..."), not as expanded here.
    for (size_t i = 0; i < o.scene_textures.size(); ++i) {
      const std::string& expanded = o.scene_textures[i];
      for (auto at = bank.source.find(expanded); at != std::string::npos;
           at = bank.source.find(expanded, at + recorded.scene_textures[i].size())) {
        bank.source.replace(at, expanded.size(), recorded.scene_textures[i]);
      }
    }
    scene.photos = std::make_shared<const TextureBank>(std::move(bank));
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
