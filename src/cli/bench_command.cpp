// `mlg_stereo bench`: per-stage timing of MLG-Stereo (median of N runs after warm-up), peak memory, and SGBM
// on the same frames in the same process, so that a figure means something on a noisy machine.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/cpu_autocast.hpp"
#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/common/frame_settings_table.hpp"
#include "mlg_stereo/common/share_paths.hpp"
#include "mlg_stereo/common/stage_names.hpp"
#include "mlg_stereo/common/cpu_threads.hpp"
#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "kernel_bench.hpp"
#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/network/ops/flop_counter.hpp"
#include "mlg_stereo/network/stage_timer.hpp"
#include "mlg_stereo/training/scene_generator.hpp"
#ifdef MLG_STEREO_HAVE_OPENCV
#include <opencv2/imgproc.hpp>

#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/matchers/frame_pipeline.hpp"
#include "mlg_stereo/matchers/scaled_matching.hpp"
#endif
#ifdef MLG_STEREO_HAVE_CUDA
#include <c10/cuda/CUDACachingAllocator.h>
#endif

namespace mlg_stereo {
namespace {

using cli::UsageError;
using cli::ValueError;
using Clock = std::chrono::steady_clock;

// Per-frame settings bench handles itself (--iters: a case each) or has no use for (no stream).
const std::vector<std::string> kOwnOptions{"iters", "warm-start"};

std::vector<cli::OptionSpec> options() {
  std::vector<cli::OptionSpec> o{
      {"config", "NAME", "a configuration with random weights instead of the shipped default model"},
      {"model", "FILE", "a model file instead of the shipped default model (what infer runs)"},
      {"size", "WxH", "input size (repeatable; default 640x480)", true},
      {"iters", "N", "iteration count, " + cli::range_text(ranges::kMinIterations, ranges::kMaxIterations) +
                         " (repeatable: a case each; default 8)", true},
      {"device", "DEV", "cpu (default) | cuda | cuda:N"},
      {"precision", "P", "auto | fp32 | fp16 | bf16 (repeatable; default auto: bf16 feature network on CPUs with "
                            "AVX512-BF16, fp32 elsewhere)", true},
      {"runs", "N", "timed runs per case, after one warm-up (default 3)"},
      {"threads", "N", "CPU threads (default: all cores)"},
      {"left", "FILE", "real left image, resized to each size (needs OpenCV)"},
      {"right", "FILE", "real right image"},
      {"no-sgbm", "", "skip the SGBM comparison"},
      {"kernels", "", "also time the operator kinds the network spends its time in (3x3 convolutions, matrix "
                      "products, 3-D convolutions at the shipped model's 640x480 shapes) in fp32 and bf16 (where the "
                      "CPU runs it), default and channels-last order: achieved GFLOP/s"},
      {"flops", "", "also count each network stage's floating-point operations in one more pass (convolutions, "
                    "matrix products, the package's attention and volume kernels; element-wise operations left "
                    "out) and print them with the GFLOP/s achieved in the timed runs"},
      {"json", "FILE", "also write the results as JSON"},
      {"help", "", "show this help"},
  };
  // The per-frame settings as infer takes them, but --iters (above). With OpenCV a case is
  // infer's frame (matchers/frame_pipeline.hpp: the network, the stages after it, upsampling), each stage
  // timed under its name; builds without OpenCV time the network alone at full scale.
  const auto frame = cli::frame_setting_options(cli::SettingDefaults::CommandLine, {}, kOwnOptions);
  o.insert(o.begin() + 4, frame.begin(), frame.end());  // after --iters
#ifdef MLG_STEREO_HAVE_OPENCV
  o.insert(o.end() - 1, cli::sgbm_preset_option());  // the SGBM timed beside the frame
  o.insert(o.end() - 1, cli::fusion_sgbm_preset_option());
#endif
  return o;
}

const cli::ArgParser& parser() {
  static const cli::ArgParser p(options());
  return p;
}

std::string usage() {
  return "usage: mlg_stereo bench [--config NAME | --model FILE] [--size WxH ...] [--iters N ...] [options]\n\n"
         "Times each stage (median of --runs after one warm-up), the whole pass, peak memory (resident on the CPU,\n"
         "allocated on CUDA), and SGBM on the same frames, of the shipped default model (what infer runs) unless\n"
         "--model or --config names another. Without --left/--right it synthesises a textured pair.\n\n"
         "options:\n" + parser().help();
}

struct Case {
  int64_t width = 640, height = 480, iterations = 8;
  std::string precision = "auto";
};

struct CaseResult {
  Case c;
  std::map<std::string, double> stages_ms;  // median per stage
  std::map<std::string, double> stages_gflop;  // with --flops
  double total_ms = 0, sgbm_ms = -1, peak_memory_mb = -1;
  std::string ran;  // what --precision ran as (common/cpu_autocast.hpp precision_ran)
};

struct BenchSettings {
  std::string config, model, device = "cpu", left, right, json;  // neither: the shipped default model
  std::string sgbm_preset = "stereo_image_proc", fusion_sgbm_preset = "opencv";  // (builds with OpenCV)
  std::vector<Case> cases;
  MatchSettings options;  // iterations per case
  int64_t runs = 3;
  int threads = 0;
  bool sgbm = true;
  bool kernels = false;  // --kernels
  bool flops = false;    // --flops
};

BenchSettings read_settings(const cli::ParsedArgs& a) {
  if (!a.positional.empty()) throw UsageError("unexpected argument '" + a.positional.front() + "'");
  if (a.has("model") && a.has("config")) throw UsageError("give --model or --config, not both");
  if (a.has("left") != a.has("right")) throw UsageError("give both --left and --right, or neither");
  BenchSettings s;
  s.config = a.value("config");
  s.model = a.value("model");
  if (s.config.empty() && s.model.empty()) s.model = require_default_model();  // as infer: time what it runs
  s.device = cli::device_value(a);
  s.left = a.value("left");
  s.right = a.value("right");
  s.json = a.value("json");
  s.options = cli::frame_setting_values(a, cli::SettingDefaults::CommandLine, kOwnOptions);
  s.runs = a.int_value("runs", 3, 1, 1000);
  s.threads = a.int_value("threads", 0, 0, 1024);
  s.sgbm = !a.flag("no-sgbm");
#ifdef MLG_STEREO_HAVE_OPENCV
  s.sgbm_preset = cli::sgbm_preset_value(a);
  s.fusion_sgbm_preset = cli::fusion_sgbm_preset_value(a);
#endif
  s.kernels = a.flag("kernels");
  s.flops = a.flag("flops");
  auto sizes = a.values("size");
  if (sizes.empty()) sizes = {"640x480"};
  std::vector<int64_t> iters;
  for (const auto& v : a.values("iters")) {
    try {
      const auto n = std::stoll(v);
      if (n < ranges::kMinIterations || n > ranges::kMaxIterations) throw std::out_of_range(v);
      iters.push_back(n);
    } catch (const std::logic_error&) {
      throw ValueError("--iters: expected " + cli::range_text(ranges::kMinIterations, ranges::kMaxIterations) +
                       ", got '" + v + "'");
    }
  }
  if (iters.empty()) iters = {8};
  auto precisions = a.values("precision");
  if (precisions.empty()) precisions = {"auto"};
  for (const auto& p : precisions) cli::precision_value_of(p, s.device);
  for (const auto& size : sizes) {
    const auto [w, h] = cli::parse_size("size", size, 64, 8192);
    for (const auto n : iters) {
      for (const auto& p : precisions) s.cases.push_back({w, h, n, p});
    }
  }
  return s;
}

// Peak resident memory of this process since the last reset (Linux: VmHWM, reset through clear_refs).
void reset_peak_rss() {
  release_freed_memory();  // what an earlier, larger case left in the heap is not this case's
  std::ofstream("/proc/self/clear_refs") << "5";
}
double peak_rss_mb() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return -1;
}

struct Pair {
  torch::Tensor left, right;  // 1 x 3 x H x W float RGB 0..255, CPU
};

Pair make_pair(const BenchSettings& s, int64_t w, int64_t h) {
#ifdef MLG_STEREO_HAVE_OPENCV
  if (!s.left.empty()) {
    auto load = [&](const std::string& path) {
      cv::Mat img = to_bgr8(read_image(path)), resized, rgb;
      cv::resize(img, resized, cv::Size(static_cast<int>(w), static_cast<int>(h)), 0, 0, cv::INTER_AREA);
      cv::cvtColor(resized, rgb, cv::COLOR_BGR2RGB);
      return torch::from_blob(rgb.data, {h, w, 3}, torch::kUInt8).permute({2, 0, 1}).unsqueeze(0).to(torch::kFloat);
    };
    return {load(s.left), load(s.right)};
  }
#else
  if (!s.left.empty()) throw std::runtime_error("--left/--right need OpenCV, which this build lacks");
#endif
  SceneGeneratorOptions o;
  o.height = h;
  o.width = w;
  o.max_disparity = std::max(8.0, 0.12 * static_cast<double>(w));
  const auto sample = SceneGenerator(o, 1).sample(0);
  return {sample.left.unsqueeze(0), sample.right.unsqueeze(0)};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

#ifdef MLG_STEREO_HAVE_OPENCV
// 1 x 3 x H x W float RGB 0..255 -> the 8-bit BGR image the matchers take.
cv::Mat bgr_of(const torch::Tensor& t) {
  auto hwc = t[0].permute({1, 2, 0}).clamp(0, 255).to(torch::kUInt8).contiguous();
  cv::Mat rgb(static_cast<int>(hwc.size(0)), static_cast<int>(hwc.size(1)), CV_8UC3, hwc.data_ptr()), bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}
#endif

double run_sgbm(const Pair& pair, int64_t max_disparity, int64_t runs, const std::string& preset) {
#ifdef MLG_STEREO_HAVE_OPENCV
  const cv::Mat l = bgr_of(pair.left), r = bgr_of(pair.right);
  MatcherSpec spec;
  spec.backend = "sgbm";
  spec.sgbm_preset = preset;
  auto sgbm = create_matcher(spec);
  MatchOptions options;
  options.max_disparity = static_cast<int>(max_disparity);
  sgbm->match(l, r, options);  // warm-up
  std::vector<double> ms;
  for (int64_t i = 0; i < runs; ++i) {
    const auto start = Clock::now();
    sgbm->match(l, r, options);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  return median(ms);
#else
  (void)pair, (void)max_disparity, (void)runs, (void)preset;
  return -1;
#endif
}

void reset_peak(const torch::Device& device) {
  if (!device.is_cuda()) return reset_peak_rss();
#ifdef MLG_STEREO_HAVE_CUDA
  c10::cuda::CUDACachingAllocator::resetPeakStats(device.index() < 0 ? 0 : device.index());
#endif
}

double peak_mb(const torch::Device& device) {
  if (!device.is_cuda()) return peak_rss_mb();
#ifdef MLG_STEREO_HAVE_CUDA
  const auto stats = c10::cuda::CUDACachingAllocator::getDeviceStats(device.index() < 0 ? 0 : device.index());
  return static_cast<double>(stats.allocated_bytes[0].peak) / (1024.0 * 1024.0);
#else
  return -1;
#endif
}

// One more pass with the operations counted, per network stage (the refinement and fusion are integer work).
std::map<std::string, double> count_stage_gflop(MlgStereo& model, const torch::Tensor& l, const torch::Tensor& r,
                                                const RunSettings& settings, const torch::Device& device) {
  std::map<std::string, double> gflop;
  const FlopCount count;
  StageTimer timer(device);
  model->forward(l, r, settings, &timer);
  timer.mark("upsampling");
  for (const auto& [stage, flops] : timer.stages_flops()) gflop[stage] = flops * 1e-9;
  gflop["lgru_per_iteration"] = gflop["lgru_iterations"] / static_cast<double>(settings.iterations);
  gflop["total"] = count.flops() * 1e-9;
  return gflop;
}

// The network's range for a build without the frame pipeline: the input range rounded up as the mlg backend
// rounds it (steps of 32 within the network's bounds), at full scale.
int64_t network_range(int max_disparity) {
  return std::clamp((max_disparity + ranges::kNetworkDisparityStep - 1) / ranges::kNetworkDisparityStep *
                        ranges::kNetworkDisparityStep,
                    ranges::kMinNetworkDisparity, ranges::kMaxNetworkDisparity);
}

struct Timings {
  std::map<std::string, std::vector<double>> stages;
  std::vector<double> totals;
  // What the network ran on, for the --flops pass: the matched size (0: the input's) and range in matched px.
  int64_t matched_width = 0, matched_height = 0, matched_range = 0;
};

#ifdef MLG_STEREO_HAVE_OPENCV
// A case as infer runs a frame (matchers/frame_pipeline.hpp): the mlg backend, the stages after it and
// upsampling, each stage under its own name (the backend's "match/<stage>" without the prefix).
Timings time_frames(const BenchSettings& s, const Case& c, const Pair& pair, const torch::Device& device) {
  MatcherSpec spec;
  spec.model = s.model;
  spec.config = s.model.empty() ? s.config : "";
  spec.device = s.device;
  spec.precision = c.precision;
  spec.num_threads = s.threads;
  spec.fusion_sgbm_preset = s.fusion_sgbm_preset;
  auto matcher = create_matcher(spec);
  const cv::Mat left = bgr_of(pair.left), right = bgr_of(pair.right);
  MatchOptions options(s.options);
  options.iterations = static_cast<int>(c.iterations);
  match_frame(*matcher, left, right, options);  // warm-up: allocator pools, position-embedding caches
  reset_peak(device);
  Timings t;
  for (int64_t i = 0; i < s.runs; ++i) {
    const auto start = Clock::now();
    const auto step = match_frame(*matcher, left, right, options);
    t.totals.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    const cv::Size matched = matching_size(left.size(), step.match.scale);
    t.matched_width = matched.width;
    t.matched_height = matched.height;
    t.matched_range = static_cast<int64_t>(std::ceil(step.match.max_disparity_used / step.match.scale_back - 1e-6));
    for (const auto& [stage, ms] : step.match.result.stage_ms) {
      if (stage == "match") continue;  // the sum of its parts below
      t.stages[stage.rfind("match/", 0) == 0 ? stage.substr(6) : stage].push_back(ms);
    }
  }
  return t;
}
#endif

// The network alone on the case's pair, prepared as the mlg backend prepares it: for the --flops pass and the
// cases of a build without OpenCV.
struct NetworkPass {
  torch::Tensor left, right;  // 1 x 3 x H x W on the device, in the storage type
  RunSettings settings;
};

// matched: the size and range the frames' network ran at (Timings; 0: the input's size and range).
NetworkPass network_pass(MlgStereo& model, const BenchSettings& s, const Case& c, const Pair& pair,
                         const torch::Device& device, const Timings& matched = {}) {
  const auto precision = parse_precision(c.precision, device);
  prepare_for_inference(model, nullptr, device, precision);
  const auto dtype = storage_dtype(precision, device);
  auto left = pair.left, right = pair.right;
  int range = s.options.max_disparity;
  if (matched.matched_width > 0 && matched.matched_width != left.size(3)) {  // a reduced input_scale
    const auto area = torch::nn::functional::InterpolateFuncOptions()
                          .size(std::vector<int64_t>{matched.matched_height, matched.matched_width})
                          .mode(torch::kArea);
    left = torch::nn::functional::interpolate(left, area);
    right = torch::nn::functional::interpolate(right, area);
    range = static_cast<int>(matched.matched_range);
  }
  NetworkPass pass{left.to(device, dtype), right.to(device, dtype),
                   RunSettings{c.iterations, network_range(range), false}};
  pass.settings.bf16_features = uses_cpu_autocast(precision, device);
  return pass;
}

#ifndef MLG_STEREO_HAVE_OPENCV
// A case in a build without OpenCV: the network's forward pass alone.
Timings time_network(MlgStereo& model, const BenchSettings& s, const Case& c, const Pair& pair,
                     const torch::Device& device) {
  const NetworkPass pass = network_pass(model, s, c, pair, device);
  const auto &l = pass.left, &r = pass.right;
  const RunSettings& settings = pass.settings;
  torch::InferenceMode guard;
  model->forward(l, r, settings);  // warm-up
  reset_peak(device);
  Timings t;
  for (int64_t i = 0; i < s.runs; ++i) {
    StageTimer timer(device);
    const auto start = Clock::now();
    model->forward(l, r, settings, &timer);
    timer.mark("upsampling");  // syncs the device for the total
    t.totals.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    for (const auto& [k, v] : timer.stages_ms()) t.stages[k].push_back(v);
  }
  return t;
}
#endif

CaseResult run_case(MlgStereo& model, const BenchSettings& s, const Case& c, const torch::Device& device) {
  const auto pair = make_pair(s, c.width, c.height);
  const auto precision = parse_precision(c.precision, device);
#ifdef MLG_STEREO_HAVE_OPENCV
  const Timings t = time_frames(s, c, pair, device);
#else
  const Timings t = time_network(model, s, c, pair, device);
#endif
  CaseResult out;
  out.c = c;
  out.ran = precision_ran(precision, device);
  out.peak_memory_mb = peak_mb(device);
  for (const auto& [k, v] : t.stages) out.stages_ms[k] = median(v);
  out.stages_ms["lgru_per_iteration"] = out.stages_ms["lgru_iterations"] / static_cast<double>(c.iterations);
  out.total_ms = median(t.totals);
  if (s.flops) {
    const NetworkPass pass = network_pass(model, s, c, pair, device, t);  // at the size the frames matched at
    torch::InferenceMode guard;
    out.stages_gflop = count_stage_gflop(model, pass.left, pass.right, pass.settings, device);
  }
  if (s.sgbm) out.sgbm_ms = run_sgbm(pair, s.options.max_disparity, s.runs, s.sgbm_preset);
  return out;
}

// The order a frame runs its stages in; others print after them.
const char* const kStageOrder[] = {"resize",           "upload",           "backbone_windows",
                                   "backbone_full_image", "fusion_and_heads", "local_cost_volume",
                                   "initial_disparity", "global_cost_volume", "lgru_prepare",
                                   "lgru_iterations",  "lgru_per_iteration", "upsampling",
                                   "download",         kBandRefinementStage, kSgbmFusionStage,
                                   kLearnedRefinementStage, kSgbmAveragingStage, kUpsamplingStage};

void print_result(const CaseResult& r, const std::string& name, const std::string& device) {
  std::cout << std::fixed << std::setprecision(1) << name << " " << r.c.width << "x" << r.c.height << ", "
            << r.c.iterations << " iterations, " << device << " " << r.c.precision
            << (r.ran != r.c.precision ? " (" + r.ran + ")" : "") << ": total " << r.total_ms << " ms";
  if (r.sgbm_ms > 0) std::cout << ", SGBM " << r.sgbm_ms << " ms, ratio " << std::setprecision(2) << r.total_ms / r.sgbm_ms;
  std::cout << std::setprecision(0) << ", peak " << r.peak_memory_mb << " MB\n";
  std::vector<std::string> order(std::begin(kStageOrder), std::end(kStageOrder));
  for (const auto& [stage, ms] : r.stages_ms) {  // a stage the list does not name yet: after the others
    if (std::find(order.begin(), order.end(), stage) == order.end()) order.push_back(stage);
  }
  for (const std::string& stage : order) {
    const auto it = r.stages_ms.find(stage);
    if (it == r.stages_ms.end()) continue;
    std::string label = stage;
    label.resize(22, ' ');
    std::cout << "    " << label << std::setw(10) << std::setprecision(1) << it->second << " ms  " << std::setw(5)
              << std::setprecision(1) << (stage == "lgru_per_iteration" ? 0.0 : 100.0 * it->second / r.total_ms)
              << " %";
    const auto g = r.stages_gflop.find(stage);
    if (g != r.stages_gflop.end()) {
      std::cout << std::setw(10) << std::setprecision(2) << g->second << " GFLOP" << std::setw(8) << std::setprecision(0)
                << (it->second > 0 ? g->second / (it->second * 1e-3) : 0.0) << " GFLOP/s";
    }
    std::cout << "\n";
  }
  const auto total = r.stages_gflop.find("total");
  if (total != r.stages_gflop.end()) {
    std::cout << "    counted " << std::setprecision(2) << total->second << " GFLOP in the network, "
              << std::setprecision(0) << total->second / (r.total_ms * 1e-3) << " GFLOP/s over the whole pass\n";
  }
}

JsonValue result_json(const CaseResult& r, const std::string& name, const std::string& device, int64_t max_disp) {
  JsonValue j = JsonValue::object();
  j["config"] = name;
  j["width"] = r.c.width;
  j["height"] = r.c.height;
  j["iterations"] = r.c.iterations;
  j["max_disparity"] = max_disp;
  j["device"] = device;
  j["precision"] = r.c.precision;
  j["precision_ran"] = r.ran;
  JsonValue stages = JsonValue::object();
  for (const auto& [k, v] : r.stages_ms) stages[k] = v;
  j["stages_ms"] = stages;
  if (!r.stages_gflop.empty()) {
    JsonValue gflop = JsonValue::object();
    for (const auto& [k, v] : r.stages_gflop) gflop[k] = v;
    j["stages_gflop"] = gflop;
  }
  j["total_ms"] = r.total_ms;
  j["sgbm_ms"] = r.sgbm_ms > 0 ? JsonValue(r.sgbm_ms) : JsonValue();
  j["ratio_vs_sgbm"] = r.sgbm_ms > 0 ? JsonValue(r.total_ms / r.sgbm_ms) : JsonValue();
  j["peak_memory_mb"] = r.peak_memory_mb;
  j["threads"] = static_cast<int64_t>(at::get_num_threads());
  return j;
}

int run(const BenchSettings& s) {
  configure_cpu_runtime(s.threads);
  const torch::Device device = parse_device(s.device);
  LoadedModel loaded;
  if (s.model.empty()) {
    loaded.model = create_model(load_builtin_config(s.config), 0);
  } else {
    loaded = load_model(s.model);
  }
  MlgStereo model = loaded.model;
  model->eval();
  const std::string name = s.model.empty() ? s.config : model->config().name + " (" + s.model + ")";
  JsonValue cases = JsonValue::array();
  for (const auto& c : s.cases) {
    const auto r = run_case(model, s, c, device);
    print_result(r, name, s.device);
    cases.push_back(result_json(r, model->config().name, s.device, s.options.max_disparity));
  }
  const JsonValue kernels = s.kernels ? cli::run_kernel_bench(device, s.runs) : JsonValue();
  if (!s.json.empty()) {
    JsonValue j = JsonValue::object();
    j["cases"] = cases;
    if (s.kernels) j["kernels"] = kernels;
    j["hardware_concurrency"] = static_cast<int64_t>(std::thread::hardware_concurrency());
    save_json_file(s.json, j);
    std::cout << "wrote " << s.json << "\n";
  }
  return 0;
}

}  // namespace

int run_bench_command(int argc, char** argv) {
  return cli::run_command("bench", parser(), usage(), argc, argv,
                          [](const cli::ParsedArgs& a) { return run(read_settings(a)); });
}

}  // namespace mlg_stereo
