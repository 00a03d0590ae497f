// `mlg_stereo train`'s data: the sample sources of its options, libtorch only without OpenCV.
#include "train_data.hpp"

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

// KIND:ROOT, or with `range` KIND:ROOT[@A..B] (as the sample sources split them), with ROOT made portable.
std::string portable_spec(const std::string& spec, bool range) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos) return spec;  // malformed: the sample source says so
  auto end = spec.size();
  if (range) {
    const auto at = spec.rfind('@');
    if (at != std::string::npos && at > colon) end = at;
  }
  return spec.substr(0, colon + 1) + portable_path(spec.substr(colon + 1, end - colon - 1)) + spec.substr(end);
}

}  // namespace

std::string portable_path(const std::string& path) {
  fs::path p(path);
  if (!p.is_absolute()) return path;
  p = p.lexically_normal();
  if (p.filename().empty() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();  // "dir/" -> "dir"
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  if (ec) return path;
  const fs::path relative = p.lexically_relative(cwd);
  return relative.empty() ? path : relative.string();
}

void make_paths_portable(TrainerOptions& o) {
  for (auto& folder : o.scene_textures) folder = portable_path(folder);
  for (auto& spec : o.datasets) spec = portable_spec(spec, false);
  for (auto& spec : o.unlabelled) spec = portable_spec(spec, true);
  if (!o.teacher.empty()) o.teacher = portable_path(o.teacher);
}

std::shared_ptr<const SampleSource> make_data(const TrainerOptions& o) {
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
