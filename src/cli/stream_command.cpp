// `mlg_stereo stream`: plays a sequence of stereo frames through each backend as a live camera would and
// reports what a robot gets: output rate, latency, warm starts and per-frame accuracy (the stream benchmark).
// Frame i arrives at i / rate seconds; whenever the matcher is free it takes the newest frame that has arrived
// (the node's single-slot queue, ros/inference_worker.hpp), so a slow matcher drops frames instead of falling
// behind. Accuracy is scored after the timed run, so scoring never delays a frame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "mlg_stereo/common/split_list.hpp"
#include "mlg_stereo/evaluation/metrics.hpp"
#include "mlg_stereo/evaluation/photometric_metrics.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/stereo_datasets.hpp"
#include "mlg_stereo/matchers/frame_pipeline.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;
using cli::UsageError;
using cli::ValueError;
using Clock = std::chrono::steady_clock;

std::vector<cli::OptionSpec> options() {
  std::vector<cli::OptionSpec> o{
      {"root", "DIR", "the sequence: a folder of frames (required), e.g. `mlg_stereo scenes --frames 100` output's scene_000"},
      {"dataset", "KIND", "its layout: middeval3 (default) | sequence | kitti2012 | kitti2015 | ... (as eval)"},
      {"pairs", "LIST", "comma-separated frame names (default: all, in name order)"},
      {"limit", "N", "the first N frames only"},
      {"backend", "LIST", "backends played one after the other (default mlg,sgbm)"},
      {"model", "FILE", "mlg weights (default: as stereo_depth.launch, models/mlg_stereo_live.safetensors)"},
      {"config", "NAME", "mlg with random weights of this configuration (plumbing checks only)"},
      {"rate", "HZ", "frame rate of the stream (default 10)"},
      {"budget-ms", "MS", "latency budget per frame for the iterations, 0 = none (default 0)"},
      {"alone", "", "also match every processed frame cold on its own and compare its accuracy (untimed)"},
      {"out", "DIR", "write summary.md and BACKEND_frames.csv (one row per processed frame)"},
      {"device", "DEV", "cpu (default) | cuda | cuda:N"},
      cli::precision_option(),
      cli::sgbm_preset_option(),
      cli::fusion_sgbm_preset_option(),
      {"threads", "N", "CPU threads, 0 = all cores (default)"},
      {"help", "", "show this help"},
  };
  // The per-frame settings at the node's defaults; without --scale the mlg backend matches at
  // stereo_depth.launch's live scale and the others at auto, as the launch file starts them.
  const auto frame = cli::frame_setting_options(cli::SettingDefaults::Node);
  o.insert(o.begin() + 8, frame.begin(), frame.end());  // after --rate
  return o;
}

const cli::ArgParser& parser() {
  static const cli::ArgParser p(options());
  return p;
}

std::string usage() {
  return "usage: mlg_stereo stream --root DIR [--rate HZ] [--backend mlg,sgbm] [options]\n\n"
         "Plays the frames at --rate as a live camera: frame i arrives at i/rate s, the matcher takes the newest\n"
         "arrived frame whenever it is free (others are dropped, as the node drops them). Per backend: output rate,\n"
         "latency from arrival to result (p50, p90, max), warm starts, iterations, and per-frame accuracy: bad-2 and\n"
         "EPE over ground-truth pixels (holes as errors), or the photometric error without ground truth; the\n"
         "first and last tenth of the processed frames show drift. --alone compares each frame with the same frame\n"
         "matched cold on its own. After the table, each stage's mean time over the outputs, named as the node's\n"
         "diagnostics name them (`latency <stage> (ms)`), to compare a stage in process with the same one through ROS.\n"
         "\noptions:\n" +
         parser().help();
}

struct StreamSettings {
  StereoDatasetKind kind = StereoDatasetKind::MiddEval3;
  std::string root, out;
  std::vector<std::string> backends, pairs;
  int64_t limit = -1;
  MatcherSpec spec;
  MatchOptions options;  // the mlg backend's; without --scale the others run at auto, as in the node
  bool scale_given = false;
  double rate = 10;
  StreamOptions stream;
  bool alone = false;
};

StreamSettings read_settings(const cli::ParsedArgs& a) {
  if (!a.positional.empty()) throw UsageError("unexpected argument '" + a.positional.front() + "'");
  a.require({"root"});
  StreamSettings s;
  s.kind = cli::dataset_kind_value(a, "middeval3");
  s.root = a.value("root");
  s.out = a.value("out");
  s.backends = cli::list_value(a, "backend", "mlg,sgbm", matcher_backends(), matcher_backends_text());
  s.pairs = split_list(a.value("pairs"), ',');
  s.limit = a.int_value("limit", -1, 1, 1000000);
  if (a.has("model") && a.has("config")) throw UsageError("give --model or --config, not both");
  s.spec.model = a.value("model");
  s.spec.config = a.value("config");
  // As stereo_depth.launch: the model distilled for the live settings, the default one where it is absent.
  if (s.spec.model.empty() && s.spec.config.empty()) s.spec.model = find_shipped_model(kLiveModelFile);
  s.spec.device = cli::device_value(a);
  s.spec.precision = cli::precision_value(a, s.spec.device);
  s.spec.num_threads = a.int_value("threads", 0, 0, 1024);
  s.spec.sgbm_preset = cli::sgbm_preset_value(a);
  s.spec.fusion_sgbm_preset = cli::fusion_sgbm_preset_value(a);
  s.options = MatchOptions(cli::frame_setting_values(a, cli::SettingDefaults::Node));
  s.options.time_budget_ms = a.double_value("budget-ms", 0);
  if (!(s.options.time_budget_ms >= 0)) throw ValueError("--budget-ms must be >= 0");
  s.scale_given = a.has("scale");
  if (!s.scale_given) s.options.input_scale = live_camera::kInputScale;
  s.rate = a.double_value("rate", 10);
  if (!(s.rate > 0 && s.rate <= 1000)) throw ValueError("--rate must be in (0, 1000] Hz");
  s.alone = a.flag("alone");
  return s;
}

std::vector<StereoDatasetSample> read_frames(const StreamSettings& s) {
  auto entries = list_stereo_dataset(s.kind, s.root);
  if (!s.pairs.empty()) {
    std::vector<StereoDatasetEntry> chosen;
    for (const auto& want : s.pairs) {
      const auto it = std::find_if(entries.begin(), entries.end(), [&](const auto& e) { return e.name == want; });
      if (it == entries.end()) throw ValueError("--pairs: no frame '" + want + "' in " + s.root);
      chosen.push_back(*it);
    }
    entries = chosen;
  }
  if (s.limit > 0 && static_cast<int64_t>(entries.size()) > s.limit) entries.resize(static_cast<size_t>(s.limit));
  std::vector<StereoDatasetSample> frames;
  for (const auto& e : entries) frames.push_back(read_stereo_sample(e));
  return frames;
}

// One frame the matcher delivered.
struct Output {
  size_t frame = 0;
  double latency_ms = 0, match_ms = 0;
  bool warm = false;
  std::string cold_reason;
  int iterations = 0;
  double last_update_px = NAN;  // the last iteration's mean update (input px), when convergence was measured
  cv::Mat disparity;
  double bad_2 = NAN, epe = NAN, photometric = NAN, bad_2_alone = NAN;
  std::map<std::string, double> stage_ms;  // the matcher's stages, named as in the node's diagnostics
};

struct Played {
  std::vector<Output> outputs;
  double duration_s = 0;
};

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The real-time playback: the matcher is busy while it matches; frames that arrive meanwhile wait in a slot
// of one, the newest replacing the older.
Played play(StereoMatcher& matcher, StereoStream& stream, const std::vector<StereoDatasetSample>& frames,
            const StreamSettings& s) {
  Played played;
  const auto start = Clock::now();
  const auto arrival = [&](size_t i) {
    return start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(i / s.rate));
  };
  size_t next = 0;  // the first frame not yet taken or dropped
  while (next < frames.size()) {
    const double elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
    const auto newest = std::min(frames.size() - 1, static_cast<size_t>(std::floor(elapsed_s * s.rate + 1e-9)));
    if (newest < next) {
      std::this_thread::sleep_until(arrival(next));
      continue;
    }
    const auto& f = frames[newest];
    const auto begin = Clock::now();
    StreamStep step = match_frame(matcher, f.left, f.right, s.options, StreamContext{&stream, newest / s.rate, ""});
    const auto end = Clock::now();
    Output o;
    o.frame = newest;
    o.latency_ms = ms_between(arrival(newest), end);
    o.match_ms = ms_between(begin, end);
    o.warm = step.warm;
    o.cold_reason = step.cold_reason;
    o.iterations = step.match.result.iterations_used;
    if (step.match.result.last_update_px >= 0) o.last_update_px = step.match.result.last_update_px;
    o.disparity = step.match.result.disparity;
    o.stage_ms = step.match.result.stage_ms;
    played.outputs.push_back(std::move(o));
    next = newest + 1;
  }
  played.duration_s = std::max(frames.size() / s.rate, std::chrono::duration<double>(Clock::now() - start).count());
  return played;
}

torch::Tensor tensor_of(const cv::Mat& m) {
  cv::Mat f;
  m.convertTo(f, CV_32F);
  return torch::from_blob(f.data, {f.rows, f.cols}, torch::kFloat).clone();
}

// bad-2 (%) and EPE over every ground-truth pixel, holes as errors; or the photometric error without truth.
void score(const StereoDatasetSample& f, const cv::Mat& disparity, double* bad_2, double* epe, double* photometric) {
  if (!f.disparity.empty()) {
    const auto gt = tensor_of(f.disparity);
    const auto m = compute_metrics(tensor_of(disparity), gt, torch::isfinite(gt));
    *bad_2 = m.bad_2;
    *epe = m.epe;
    return;
  }
  const auto d = tensor_of(disparity);
  *photometric = photometric_metrics(tensor_of(to_grey8(f.left)), tensor_of(to_grey8(f.right)), d,
                                     torch::full_like(d, NAN))
                     .photometric_error;
}

void score_outputs(StereoMatcher& matcher, const std::vector<StereoDatasetSample>& frames, const StreamSettings& s,
                   bool alone, std::vector<Output>& outputs) {
  MatchOptions cold = s.options;  // each frame on its own
  cold.warm_start = false;
  for (auto& o : outputs) {
    const auto& f = frames[o.frame];
    score(f, o.disparity, &o.bad_2, &o.epe, &o.photometric);
    if (!alone || f.disparity.empty()) continue;
    const auto step = match_frame(matcher, f.left, f.right, cold);
    double epe = 0, photometric = 0;
    score(f, step.match.result.disparity, &o.bad_2_alone, &epe, &photometric);
  }
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
  return v[std::min(i, v.size() - 1)];
}

double mean_of(const std::vector<Output>& outs, double Output::*field, size_t from, size_t to) {
  double sum = 0;
  size_t n = 0;
  for (size_t i = from; i < to && i < outs.size(); ++i) {
    if (std::isfinite(outs[i].*field)) sum += outs[i].*field, ++n;
  }
  return n ? sum / static_cast<double>(n) : NAN;
}

std::string fixed(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

// One row of the summary table.
std::string summary_row(const std::string& name, size_t frames, const Played& p, bool truth) {
  const auto& o = p.outputs;
  std::vector<double> latency;
  size_t warm = 0;
  double iterations = 0, worst_ratio = NAN;
  size_t over = 0;
  for (const auto& out : o) {
    latency.push_back(out.latency_ms);
    warm += out.warm ? 1 : 0;
    iterations += out.iterations;
    if (std::isfinite(out.bad_2_alone)) {
      const double ratio = out.bad_2 / std::max(out.bad_2_alone, 1e-9);
      worst_ratio = std::isfinite(worst_ratio) ? std::max(worst_ratio, ratio) : ratio;
      over += ratio > 1.1 ? 1 : 0;
    }
  }
  const size_t tenth = std::max<size_t>(1, o.size() / 10);
  const auto measure = truth ? &Output::bad_2 : &Output::photometric;
  std::ostringstream row;
  row << "| " << name << " | " << frames << " | " << o.size() << " | " << fixed(o.size() / p.duration_s, 2) << " | "
      << fixed(percentile(latency, 0.5), 0) << " / " << fixed(percentile(latency, 0.9), 0) << " / "
      << fixed(percentile(latency, 1.0), 0) << " | " << (o.empty() ? 0 : 100 * warm / o.size()) << " | "
      << fixed(o.empty() ? NAN : iterations / o.size(), 1) << " | " << fixed(mean_of(o, measure, 0, o.size()), 2)
      << " | " << fixed(mean_of(o, &Output::bad_2_alone, 0, o.size()), 2) << " | " << fixed(worst_ratio, 2) << " ("
      << over << ") | " << fixed(mean_of(o, measure, 0, tenth), 2) << " / "
      << fixed(mean_of(o, measure, o.size() - tenth, o.size()), 2) << " |\n";
  return row.str();
}

// Each stage's mean over the outputs, in the form of the node's diagnostics (`latency <stage> (ms)`), so that a
// stage in process compares with the same stage through ROS. "match" is the sum of the "match/" stages.
std::string stage_line(const std::string& name, const std::vector<Output>& outputs) {
  std::map<std::string, std::pair<double, size_t>> sums;
  for (const auto& o : outputs) {
    for (const auto& [stage, ms] : o.stage_ms) {
      auto& [sum, n] = sums[stage];
      sum += ms;
      ++n;
    }
  }
  std::ostringstream line;
  line << name << " stages, ms (means over its " << outputs.size() << " outputs):";
  const char* separator = " ";
  for (const auto& [stage, sum_n] : sums) {
    line << separator << stage << " " << fixed(sum_n.first / static_cast<double>(sum_n.second), 2);
    separator = ", ";
  }
  return line.str() + "\n";
}

void write_frames_csv(const fs::path& path, const Played& p) {
  std::ofstream csv(path);
  csv << "frame,latency_ms,match_ms,warm,cold_reason,iterations,last_update_px,bad_2,epe,photometric_error,bad_2_alone\n";
  for (const auto& o : p.outputs) {
    csv << o.frame << "," << fixed(o.latency_ms, 1) << "," << fixed(o.match_ms, 1) << "," << (o.warm ? 1 : 0) << ",\""
        << o.cold_reason << "\"," << o.iterations << "," << fixed(o.last_update_px, 3) << "," << fixed(o.bad_2, 3) << "," << fixed(o.epe, 3) << ","
        << fixed(o.photometric, 3) << "," << fixed(o.bad_2_alone, 3) << "\n";
  }
}

int run(const StreamSettings& s) {
  const auto frames = read_frames(s);
  if (frames.empty()) throw std::runtime_error("no frames in " + s.root);
  const bool truth = !frames.front().disparity.empty();
  std::ostringstream md;
  md << "# stream " << s.root << ": " << frames.size() << " frames at " << s.rate << " Hz, budget "
     << s.options.time_budget_ms << " ms\n\nSettings: " << describe_settings(s.options)
     << (s.scale_given ? "" : " (input_scale: mlg's; the others auto)") << "\n\n"
     << "| backend | frames | outputs | rate Hz | latency p50 / p90 / max ms | warm % | iterations | "
     << (truth ? "bad-2 %" : "photometric error") << " | bad-2 alone % | worst ratio to alone (> 1.1) | first / last tenth |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::string stages;  // after the table
  for (const auto& backend : s.backends) {
    StreamSettings run = s;  // what this backend gets
    if (!s.scale_given && backend != "mlg") run.options.input_scale = kAutomaticScale;
    MatcherSpec spec = s.spec;
    spec.backend = backend;
    if (backend == "sgbm") spec.model.clear();
    if (backend != "mlg") spec.config.clear();
    auto matcher = create_matcher(spec);
    StereoStream stream(s.stream);
    // One untimed frame first: the first pass allocates and checks operators, as a node's warm-up does.
    match_frame(*matcher, frames.front().left, frames.front().right, run.options);
    std::cerr << "playing " << frames.size() << " frames through " << matcher->name() << "\n";
    Played played = play(*matcher, stream, frames, run);
    score_outputs(*matcher, frames, run, run.alone && backend != "sgbm", played.outputs);
    md << summary_row(backend, frames.size(), played, truth);
    stages += "\n" + stage_line(backend, played.outputs);
    if (!s.out.empty()) {
      fs::create_directories(s.out);
      write_frames_csv(fs::path(s.out) / (backend + "_frames.csv"), played);
    }
  }
  md << stages;
  std::cout << md.str();
  if (!s.out.empty()) std::ofstream(fs::path(s.out) / "summary.md") << md.str();
  return 0;
}

}  // namespace

int run_stream_command(int argc, char** argv) {
  return cli::run_command("stream", parser(), usage(), argc, argv,
                          [](const cli::ParsedArgs& a) { return run(read_settings(a)); });
}

}  // namespace mlg_stereo
