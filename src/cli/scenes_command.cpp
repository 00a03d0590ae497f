// `mlg_stereo scenes`: writes generated stereo scenes with exact ground truth in the MiddEval3 layout
// (im0.png, im1.png, disp0GT.pfm, mask0nocc.png, calib.txt with the range), to look at what training sees and to evaluate on scenes
// from a seed no run trained on (`mlg_stereo eval --dataset middeval3 --root DIR`); with --frames, the frames
// of a moving camera (`mlg_stereo stream --root DIR/scene_000`).
#include <cmath>
#include <fstream>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/pfm.hpp"
#include "mlg_stereo/data/texture_bank_loader.hpp"
#include "mlg_stereo/training/scene_generator.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;

const cli::ArgParser& parser() {
  static const cli::ArgParser p({
      {"out", "DIR", "output folder; scene N goes to DIR/scene_NNN (required)"},
      {"count", "N", "number of scenes (default 8)"},
      {"size", "WxH", "scene size (default 640x320)"},
      {"max-disp", "D", "largest disparity, px (default 192)"},
      {"seed", "N", "generator seed (default 1000; training runs use small seeds)"},
      {"realistic", "", "the realistic mix (ground planes, far backgrounds, low light, grey views, ...)"},
      {"textures", "DIR", "photo texture folder (repeatable; with --realistic)", true},
      {"frames", "N", "a moving camera: N frames of each scene, DIR/scene_NNN/frame_NNNN (default 1: still scenes)"},
      {"pan", "PX", "with --frames: px per frame every surface moves sideways (a turning camera, default 2)"},
      {"lateral", "B", "with --frames: sideways translation in baselines per frame, shift B x disparity (default 0.01)"},
      {"help", "", "show this help"},
  });
  return p;
}

// [3, H, W] float RGB 0..255 -> 8-bit BGR.
cv::Mat to_bgr(const torch::Tensor& rgb) {
  const auto hwc = rgb.round().clamp(0, 255).to(torch::kByte).flip({0}).permute({1, 2, 0}).contiguous();
  return cv::Mat(static_cast<int>(hwc.size(0)), static_cast<int>(hwc.size(1)), CV_8UC3, hwc.data_ptr()).clone();
}

cv::Mat to_mat(const torch::Tensor& plane, int type) {
  const auto c = plane.contiguous();
  return cv::Mat(static_cast<int>(c.size(0)), static_cast<int>(c.size(1)), type, c.data_ptr()).clone();
}

// The range the scenes were generated for, as Middlebury's calib.txt publishes it (ndisp): what `eval` gives
// every backend on them. The scenes have no camera, so the file has no cam0/cam1/baseline.
void write_calib(const fs::path& dir, const SceneGeneratorOptions& o) {
  std::ofstream(dir / "calib.txt") << "width=" << o.width << "\nheight=" << o.height
                                    << "\nndisp=" << static_cast<int>(std::ceil(o.max_disparity)) << "\n";
}

void write_scene(const fs::path& dir, const StereoSample& s, const SceneGeneratorOptions& o) {
  fs::create_directories(dir);
  write_calib(dir, o);
  write_image((dir / "im0.png").string(), to_bgr(s.left));
  write_image((dir / "im1.png").string(), to_bgr(s.right));
  write_pfm((dir / "disp0GT.pfm").string(), to_mat(s.disparity[0].to(torch::kFloat), CV_32FC1));
  write_image((dir / "mask0nocc.png").string(), to_mat((s.valid[0] > 0.5).to(torch::kByte) * 255, CV_8UC1));
}

std::string numbered(const char* pattern, int64_t n) {
  char name[32];
  std::snprintf(name, sizeof(name), pattern, static_cast<long long>(n));
  return name;
}

int run(const cli::ParsedArgs& a) {
  a.require({"out"});
  SceneGeneratorOptions o;
  std::tie(o.width, o.height) = cli::parse_size("size", a.value("size", "640x320"), 16, 8192);
  o.max_disparity = a.double_value("max-disp", 192);
  if (a.flag("realistic")) o = realistic_scene_options(o);
  if (a.has("textures")) {
    if (!a.flag("realistic")) throw cli::UsageError("--textures needs --realistic");
    o.photos = std::make_shared<const TextureBank>(load_texture_bank(a.values("textures")));
  }
  const int64_t count = a.int_value("count", 8, 1, 100000);
  const SceneGenerator generator(o, static_cast<uint64_t>(a.int_value("seed", 1000, 0, 2147483647)));
  const int64_t frames = a.int_value("frames", 1, 1, 100000);
  CameraMotion motion;
  motion.pan_px = a.double_value("pan", 2.0);
  motion.lateral = a.double_value("lateral", 0.01);
  if (frames == 1 && (a.has("pan") || a.has("lateral"))) throw cli::UsageError("--pan and --lateral need --frames");
  for (int64_t i = 0; i < count; ++i) {
    const fs::path scene = fs::path(a.value("out")) / numbered("scene_%03lld", i);
    if (frames == 1) {
      write_scene(scene, generator.sample(static_cast<uint64_t>(i)), o);
      continue;
    }
    for (int64_t f = 0; f < frames; ++f)
      write_scene(scene / numbered("frame_%04lld", f), generator.sample_in_motion(static_cast<uint64_t>(i), f, motion), o);
  }
  std::cout << "wrote " << count << " scenes of " << o.width << "x" << o.height;
  if (frames > 1) std::cout << ", " << frames << " frames each (scene_NNN/frame_NNNN)";
  std::cout << " to " << a.value("out") << "\n";
  return 0;
}

}  // namespace

int run_scenes_command(int argc, char** argv) {
  return cli::run_command("scenes", parser(),
                          "usage: mlg_stereo scenes --out DIR [--count N] [--size WxH] [--max-disp D] [--seed N] "
                          "[--realistic [--textures DIR]]\n\noptions:\n" + parser().help(),
                          argc, argv, run);
}

}  // namespace mlg_stereo
