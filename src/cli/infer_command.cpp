// `mlg_stereo infer`: one stereo pair in, disparity (PFM, KITTI PNG, colour), depth and a point cloud out; or a
// folder of frames matched as one stream (--sequence), through the same StereoStream as the node.
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "mlg_stereo/geometry/stereo_geometry.hpp"
#include "mlg_stereo/io/calibration.hpp"
#include "mlg_stereo/io/colormap.hpp"
#include "mlg_stereo/io/disparity_png.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/pfm.hpp"
#include "mlg_stereo/io/ply.hpp"
#include "mlg_stereo/io/stereo_datasets.hpp"
#include "mlg_stereo/matchers/frame_pipeline.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/matchers/stereo_stream.hpp"
#include "mlg_stereo/network/model_config.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;
using cli::UsageError;
using cli::ValueError;
using Clock = std::chrono::steady_clock;

// Frames of --sequence are this far apart in the stream (as eval --warm-start: a 10 Hz camera).
constexpr double kSequenceFrameInterval = 0.1;

struct InferSettings {
  std::string left, right, out_dir;
  std::string sequence;  // --sequence: a folder of frames instead of --left/--right
  StereoDatasetKind kind = StereoDatasetKind::MiddEval3;
  MatcherSpec spec;
  MatchOptions options;  // the table's settings; max_disparity in input px, input_scale the matching scale
  std::optional<StereoCalibration> calib;
};

std::vector<cli::OptionSpec> options() {
  std::vector<cli::OptionSpec> o{
      {"left", "FILE", "left rectified image (required unless --sequence)"},
      {"right", "FILE", "right rectified image (required unless --sequence)"},
      {"out", "DIR", "output folder, created if needed (required); with --sequence one subfolder a frame"},
      {"sequence", "DIR", "a folder of frames (layout --dataset), matched in name order as one stream, frames "
                          "0.1 s apart, instead of --left/--right"},
      {"dataset", "KIND", "layout of --sequence: middeval3 (default: one subfolder a frame, as `scenes --frames` "
                          "writes) | sequence (Karlsruhe I1_/I2_ files) | kitti2012 | kitti2015 | ... (as eval)"},
      {"backend", "NAME", "mlg (default) | sgbm | torchscript"},
      {"model", "FILE", "weights: .safetensors (mlg) or TorchScript .pt (torchscript)"},
      {"config", "NAME", "mlg only: configuration with random weights (plumbing and speed checks)"},
      {"device", "DEV", "cpu (default) | cuda | cuda:N"},
      cli::precision_option(),
      cli::sgbm_preset_option(),
      cli::fusion_sgbm_preset_option(),
      {"threads", "N", "CPU threads, 0 = all cores (default)"},
      {"calib", "FILE", "Middlebury calib.txt or KITTI/Karlsruhe calibration file"},
      {"fx", "F", "focal length in pixels (instead of --calib)"},
      {"baseline", "B", "baseline in metres"},
      {"cx", "CX", "left principal point x, pixels"},
      {"cx-right", "CXR", "right principal point x (default: --cx)"},
      {"cy", "CY", "principal point y, pixels"},
      {"help", "", "show this help"},
  };
  // The per-frame settings; --warm-start only with --sequence (each frame from the previous one's result while
  // the stream is continuous, stopping once the mean update is below the node's convergence_px).
  const auto frame = cli::frame_setting_options(cli::SettingDefaults::CommandLine);
  o.insert(o.begin() + 8, frame.begin(), frame.end());  // after --config
  return o;
}

const cli::ArgParser& parser() {
  static const cli::ArgParser p(options());
  return p;
}

std::string usage() {
  return "usage: mlg_stereo infer --left L --right R --out DIR [options]\n"
         "       mlg_stereo infer --sequence DIR [--dataset KIND] [--warm-start] --out DIR [options]\n\n"
         "Writes disparity.pfm, disparity.png (KITTI 16-bit), disparity_color.png and, with a calibration,\n"
         "depth.pfm (metres, NaN = no depth) and cloud.ply; with --sequence into OUT/<frame>/ for each frame.\n\n"
         "options:\n" +
         parser().help();
}

std::string one_of(const cli::ParsedArgs& a, const std::string& name, const std::string& fallback,
                   const std::vector<std::string>& allowed) {
  const std::string v = a.value(name, fallback);
  for (const std::string& ok : allowed) {
    if (v == ok) return v;
  }
  std::string list;
  for (const std::string& ok : allowed) list += (list.empty() ? "" : ", ") + ok;
  throw ValueError("--" + name + ": unknown value '" + v + "' (allowed: " + list + ")");
}

double positive(const cli::ParsedArgs& a, const std::string& name) {
  const double v = a.double_value(name, 0.0);
  if (!(v > 0)) throw ValueError("--" + name + " must be > 0, got " + a.value(name));
  return v;
}

std::optional<StereoCalibration> calibration(const cli::ParsedArgs& a) {
  const bool manual = a.has("fx") || a.has("baseline") || a.has("cx") || a.has("cy") || a.has("cx-right");
  if (a.has("calib") && manual) throw UsageError("give --calib or --fx/--baseline/--cx/--cy, not both");
  if (a.has("calib")) return load_calibration(a.value("calib"));
  if (!manual) return std::nullopt;
  a.require({"fx", "baseline", "cx", "cy"});
  StereoCalibration c;
  c.fx = positive(a, "fx");
  c.baseline_m = positive(a, "baseline");
  c.cx_left = a.double_value("cx", 0.0);
  c.cx_right = a.double_value("cx-right", c.cx_left);
  c.cy = a.double_value("cy", 0.0);
  c.validate();
  return c;
}

void resolve_model(const cli::ParsedArgs& a, MatcherSpec& spec) {
  spec.model = a.value("model");
  spec.config = a.value("config");
  if (a.has("model") && a.has("config")) throw UsageError("give --model or --config, not both");
  if (spec.backend == "torchscript" && spec.model.empty()) {
    throw UsageError("--backend torchscript needs --model FILE.pt");
  }
  if (spec.backend == "sgbm" && (a.has("model") || a.has("config"))) {
    std::cerr << "infer: warning: --model/--config are ignored by the sgbm backend\n";
  }
  if (spec.backend != "mlg" || !spec.model.empty() || !spec.config.empty()) return;
  spec.model = require_default_model();  // named in the summary
}

InferSettings read_settings(const cli::ParsedArgs& a) {
  if (!a.positional.empty()) throw UsageError("unexpected argument '" + a.positional.front() + "'");
  InferSettings s;
  if (a.has("sequence")) {
    if (a.has("left") || a.has("right")) throw UsageError("give --sequence or --left/--right, not both");
    a.require({"out"});
    s.sequence = a.value("sequence");
    s.kind = cli::dataset_kind_value(a, "middeval3");
  } else {
    if (a.has("dataset") || a.has("warm-start")) throw UsageError("--dataset and --warm-start need --sequence");
    a.require({"left", "right", "out"});
    s.left = a.value("left");
    s.right = a.value("right");
  }
  s.out_dir = a.value("out");
  s.spec.backend = one_of(a, "backend", "mlg", matcher_backends());
  s.spec.device = cli::device_value(a);
  s.spec.precision = cli::precision_value(a, s.spec.device);
  s.spec.num_threads = a.int_value("threads", 0, 0, 1024);
  s.spec.sgbm_preset = cli::sgbm_preset_value(a);
  s.spec.fusion_sgbm_preset = cli::fusion_sgbm_preset_value(a);
  s.options = MatchOptions(cli::frame_setting_values(a, cli::SettingDefaults::CommandLine));
  // A warm start stops iterating as the node does unless --convergence says otherwise.
  if (s.options.warm_start && !a.has("convergence")) s.options.convergence_px = node_match_settings().convergence_px;
  s.calib = calibration(a);
  resolve_model(a, s.spec);
  return s;
}

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

cv::Mat read_input(const std::string& path) {
  cv::Mat image = read_image(path);
  const int t = image.type();
  if (t != CV_8UC1 && t != CV_8UC3 && t != CV_8UC4 && t != CV_16UC1) {
    throw std::runtime_error("unsupported image type " + type_name(t) + " (expected 8-bit grey/BGR/BGRA or 16-bit grey): " + path);
  }
  return image;
}

std::string size_string(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

double valid_fraction(const cv::Mat& disparity) {
  const cv::Mat valid = disparity == disparity;  // false for NaN
  return disparity.empty() ? 0.0 : cv::countNonZero(valid) / static_cast<double>(disparity.total());
}

void write_outputs(const InferSettings& s, const std::string& out_dir, const cv::Mat& left, const cv::Mat& disparity) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir)) throw std::runtime_error("cannot create output folder " + out_dir);
  const auto out = [&](const char* name) {
    const std::string path = (fs::path(out_dir) / name).string();
    std::cout << "writing " << path << "\n" << std::flush;
    return path;
  };
  write_pfm(out("disparity.pfm"), disparity);
  write_disparity_png(out("disparity.png"), disparity);
  write_image(out("disparity_color.png"), colorize_disparity(disparity));
  if (!s.calib) return;
  write_pfm(out("depth.pfm"), disparity_to_depth(disparity, *s.calib));
  write_ply(out("cloud.ply"), disparity_to_points(disparity, *s.calib), to_bgr8(left));
}

std::unique_ptr<StereoMatcher> load_matcher(const InferSettings& s) {
  std::cout << "loading model (" << s.spec.backend << (s.spec.model.empty() ? "" : ", " + s.spec.model) << ")...\n"
            << std::flush;
  return create_matcher(s.spec);
}

int run(const InferSettings& s) {
  const auto start = Clock::now();
  std::cout << "reading " << s.left << " and " << s.right << "...\n" << std::flush;
  const cv::Mat left = read_input(s.left);
  const cv::Mat right = read_input(s.right);
  if (left.size() != right.size()) {
    throw std::runtime_error("left and right images differ in size: " + s.left + " is " + size_string(left) + ", " +
                             s.right + " is " + size_string(right));
  }
  const std::unique_ptr<StereoMatcher> matcher = load_matcher(s);
  std::cout << "matching " << size_string(left) << "...\n" << std::flush;
  const auto match_start = Clock::now();
  const ScaledMatch match = match_frame(*matcher, left, right, s.options).match;
  const MatchResult& result = match.result;
  const double match_ms = ms_since(match_start);
  write_outputs(s, s.out_dir, left, result.disparity);
  const cv::Size matched = matching_size(left.size(), match.scale);
  std::cout << std::fixed << std::setprecision(3) << "done: backend " << matcher->name() << ", " << size_string(left)
            << " matched at " << matched.width << "x" << matched.height << " (scale " << match.scale
            << (match.automatic ? ", auto" : "") << ")" << std::setprecision(1) << ", max disparity "
            << result.max_disparity_used << " input px";
  if (result.iterations_used > 0) std::cout << ", " << result.iterations_used << " iterations";
  std::cout << ", matching " << match_ms << " ms, total " << ms_since(start) << " ms, valid "
            << 100.0 * valid_fraction(result.disparity) << "% of pixels\n";
  return 0;
}

// --sequence: the frames one after the other through one StereoStream, as the node feeds it.
int run_sequence(const InferSettings& s) {
  const auto entries = list_stereo_dataset(s.kind, s.sequence);
  const std::unique_ptr<StereoMatcher> matcher = load_matcher(s);
  StereoStream stream;
  StreamContext context{&stream, 0.0, ""};
  for (size_t i = 0; i < entries.size(); ++i) {
    const StereoDatasetSample frame = read_stereo_sample(entries[i]);
    const auto start = Clock::now();
    context.stamp_s = kSequenceFrameInterval * static_cast<double>(i);
    const StreamStep step = match_frame(*matcher, frame.left, frame.right, s.options, context);
    const double match_ms = ms_since(start);
    write_outputs(s, (fs::path(s.out_dir) / frame.name).string(), frame.left, step.match.result.disparity);
    std::cout << std::fixed << std::setprecision(1) << "frame " << frame.name << ": "
              << (step.warm ? "warm" : "cold (" + step.cold_reason + ")");
    if (step.match.result.iterations_used > 0) std::cout << ", " << step.match.result.iterations_used << " iterations";
    std::cout << ", " << match_ms << " ms, valid " << 100.0 * valid_fraction(step.match.result.disparity) << "%\n";
  }
  std::cout << "done: " << entries.size() << " frames of " << s.sequence << ", backend " << matcher->name() << "\n";
  return 0;
}

}  // namespace

int run_infer_command(int argc, char** argv) {
  return cli::run_command("infer", parser(), usage(), argc, argv,
                          [](const cli::ParsedArgs& a) {
                            const InferSettings s = read_settings(a);
                            return s.sequence.empty() ? run(s) : run_sequence(s);
                          });
}

}  // namespace mlg_stereo
