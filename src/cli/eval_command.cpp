// `mlg_stereo eval`: runs one or more backends over a dataset with ground truth and reports the Middlebury and
// KITTI metrics per pair and on average, as Markdown and JSON tables side by side, with colour error maps.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/common/split_list.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/io/colormap.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/stereo_datasets.hpp"
#include "mlg_stereo/matchers/scaled_matching.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/training/metrics.hpp"
#include "mlg_stereo/training/photometric_metrics.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;
using cli::UsageError;
using cli::ValueError;

const cli::ArgParser& parser() {
  static const cli::ArgParser p({
      {"dataset", "KIND", "middlebury2001 | middeval3 | sceneflow | kitti2012 | kitti2015 | eth3d | sequence (required)"},
      {"root", "DIR", "dataset folder (required)"},
      {"backend", "LIST", "comma-separated backends run side by side (default mlg,sgbm)"},
      {"model", "FILE", "mlg weights (default: the shipped model), or a comma-separated list: one mlg column per "
                        "file, named mlg:<file stem>; torchscript: the .pt file"},
      {"config", "NAME", "mlg with random weights of this configuration (plumbing checks only)"},
      {"iters", "N", "refinement iterations, 1..64 (default 32)"},
      {"max-disp", "D", "disparity range in input-image pixels, 16..3072 (default 256)"},
      {"scale", "S", "match at S times the input size, or auto (default): the range fits the model's trained one"},
      {"pairs", "LIST", "comma-separated pair names to evaluate (default: all)"},
      {"limit", "N", "evaluate the first N pairs only"},
      {"out", "DIR", "write results.md, results.json and error_maps/BACKEND/PAIR_{error,disparity}.png"},
      {"device", "DEV", "cpu (default) | cuda | cuda:N"},
      {"precision", "P", "fp32 (default) | fp16 | bf16"},
      {"threads", "N", "CPU threads, 0 = all cores (default)"},
      {"holes-not-errors", "", "bad-x over predicted pixels only (default: holes count as errors)"},
      {"help", "", "show this help"},
  });
  return p;
}

std::string usage() {
  return "usage: mlg_stereo eval --dataset KIND --root DIR [--backend mlg,sgbm] [options]\n\n"
         "Metrics: EPE (px, predicted pixels), bad 0.5/1/2/3 (% > x px), D1 (% > 3 px and > 5%), density.\n"
         "All pixels with ground truth, and non-occluded ones where the dataset has masks. Error maps:\n"
         "black no ground truth, magenta hole, dark green < 0.5, green < 1, yellow < 2, orange < 3, red >= 3 px.\n"
         "Pairs without ground truth: photometric error (grey levels, right image warped into the left, holes\n"
         "filled from the background) and left-right consistency (% of pixels within 1 px, holes inconsistent).\n\n"
         "options:\n" + parser().help();
}

struct EvalSettings {
  StereoDatasetKind kind{};
  std::string root, out;
  std::vector<std::string> backends, pairs;
  int64_t limit = -1;
  MatcherSpec spec;
  MatchOptions options;
  double scale = kAutomaticScale;
  bool holes_are_errors = true;
};

EvalSettings read_settings(const cli::ParsedArgs& a) {
  if (!a.positional.empty()) throw UsageError("unexpected argument '" + a.positional.front() + "'");
  a.require({"dataset", "root"});
  EvalSettings s;
  try {
    s.kind = parse_stereo_dataset_kind(a.value("dataset"));
  } catch (const std::invalid_argument& e) {
    throw ValueError(std::string("--dataset: ") + e.what());
  }
  s.root = a.value("root");
  s.out = a.value("out");
  s.backends = split_list(a.value("backend", "mlg,sgbm"), ',');
  if (s.backends.empty()) throw ValueError("--backend: no backend named");
  for (const auto& b : s.backends) {
    const auto& known = matcher_backends();
    if (std::find(known.begin(), known.end(), b) == known.end()) {
      throw ValueError("--backend: unknown backend '" + b + "' (allowed: " + matcher_backends_text() + ")");
    }
  }
  s.pairs = split_list(a.value("pairs"), ',');
  s.limit = a.int_value("limit", -1, 1, 1000000);
  if (a.has("model") && a.has("config")) throw UsageError("give --model or --config, not both");
  s.spec.model = a.value("model");
  s.spec.config = a.value("config");
  s.spec.device = a.value("device", "cpu");
  if (!is_device_name(s.spec.device)) {
    throw ValueError("--device: unknown value '" + s.spec.device + "' (allowed: cpu, cuda, cuda:N)");
  }
  s.spec.precision = a.value("precision", "fp32");
  s.spec.num_threads = a.int_value("threads", 0, 0, 1024);
  s.options.iterations = a.int_value("iters", 32, ranges::kMinIterations, ranges::kMaxIterations);
  s.options.max_disparity = a.int_value("max-disp", 256, ranges::kMinDisparityRange, ranges::kMaxDisparityRange);
  s.scale = cli::parse_scale(a, "scale");
  s.holes_are_errors = !a.flag("holes-not-errors");
  return s;
}

std::vector<StereoDatasetEntry> select_pairs(const EvalSettings& s) {
  std::vector<StereoDatasetEntry> chosen;
  for (auto& e : list_stereo_dataset(s.kind, s.root)) {
    if (!s.pairs.empty() && std::find(s.pairs.begin(), s.pairs.end(), e.name) == s.pairs.end()) continue;
    chosen.push_back(std::move(e));
  }
  for (const auto& want : s.pairs) {
    if (std::none_of(chosen.begin(), chosen.end(), [&](const auto& e) { return e.name == want; })) {
      throw ValueError("--pairs: no pair '" + want + "' in " + s.root);
    }
  }
  if (s.limit > 0 && static_cast<int64_t>(chosen.size()) > s.limit) chosen.resize(static_cast<size_t>(s.limit));
  if (chosen.empty()) throw std::runtime_error(s.root + ": no " + to_string(s.kind) + " pairs");
  return chosen;
}

torch::Tensor tensor_of(const cv::Mat& m) {
  cv::Mat f;
  m.convertTo(f, CV_32F);
  return torch::from_blob(f.data, {f.rows, f.cols}, torch::kFloat).clone();
}

struct PairResult {
  std::string pair;
  bool has_truth = false;
  DisparityMetrics all, nonocc;
  bool has_nonocc = false;
  PhotometricMetrics photometric;  // pairs without ground truth
  double ms = 0;
  double scale = 1;
};

struct BackendResult {
  std::string backend, label;  // backend: the column name ("sgbm", "mlg" or "mlg:<model stem>")
  std::string kind, model;     // what create_matcher gets: mlg | sgbm | torchscript, and the model file
  std::vector<PairResult> pairs;
  MetricsAccumulator all, nonocc;
  explicit BackendResult(bool holes) : all(holes), nonocc(holes) {}
};

JsonValue metrics_json(const DisparityMetrics& m) {
  JsonValue j = JsonValue::object();
  auto num = [](double v) { return std::isfinite(v) ? JsonValue(v) : JsonValue(); };
  j["epe"] = num(m.epe);
  j["bad_0_5"] = num(m.bad_0_5);
  j["bad_1"] = num(m.bad_1);
  j["bad_2"] = num(m.bad_2);
  j["bad_3"] = num(m.bad_3);
  j["d1"] = num(m.d1);
  j["density"] = num(m.density);
  j["evaluated_pixels"] = m.evaluated_pixels;
  return j;
}

std::string row(const std::string& pair, const std::string& backend, const DisparityMetrics& m, double ms) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2) << "| " << pair << " | " << backend << " | " << m.epe << " | " << m.bad_0_5
    << " | " << m.bad_1 << " | " << m.bad_2 << " | " << m.bad_3 << " | " << m.d1 << " | " << 100.0 * m.density
    << " | ";
  if (ms >= 0) o << std::setprecision(0) << ms;
  o << " |\n";
  return o.str();
}

std::string table(const std::vector<BackendResult>& results, bool nonocc) {
  std::string t =
      "| pair | backend | EPE px | bad 0.5 % | bad 1 % | bad 2 % | bad 3 % | D1 % | density % | time ms |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n";
  const size_t n = results.front().pairs.size();
  for (size_t i = 0; i < n; ++i) {
    for (const auto& r : results) {
      const auto& p = r.pairs[i];
      if (p.has_truth && (!nonocc || p.has_nonocc)) t += row(p.pair, r.backend, nonocc ? p.nonocc : p.all, p.ms);
    }
  }
  for (const auto& r : results) {
    double ms = 0;
    int64_t with_truth = 0;
    for (const auto& p : r.pairs) ms += p.has_truth ? p.ms : 0.0, with_truth += p.has_truth;
    t += row("**mean of " + std::to_string(with_truth) + "**", r.backend,
             nonocc ? r.nonocc.mean_per_pair() : r.all.mean_per_pair(), ms / std::max<int64_t>(with_truth, 1));
  }
  return t;
}

std::string photometric_row(const std::string& pair, const std::string& backend, const PhotometricMetrics& m, double ms) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2) << "| " << pair << " | " << backend << " | " << m.photometric_error << " | "
    << m.lr_consistency << " | " << 100.0 * m.density << " | " << std::setprecision(0) << ms << " |\n";
  return o.str();
}

// Pairs without ground truth; the mean row averages each measure over the pairs.
std::string photometric_table(const std::vector<BackendResult>& results) {
  std::string t = "| pair | backend | photometric error (grey levels) | LR consistency % | density % | time ms |\n"
                  "|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < results.front().pairs.size(); ++i) {
    for (const auto& r : results) {
      const auto& p = r.pairs[i];
      if (!p.has_truth) t += photometric_row(p.pair, r.backend, p.photometric, p.ms);
    }
  }
  for (const auto& r : results) {
    PhotometricMetrics mean;
    double ms = 0;
    int64_t n = 0;
    for (const auto& p : r.pairs) {
      if (p.has_truth) continue;
      mean.photometric_error += p.photometric.photometric_error;
      mean.lr_consistency += p.photometric.lr_consistency;
      mean.density += p.photometric.density;
      ms += p.ms;
      ++n;
    }
    const double k = 1.0 / static_cast<double>(std::max<int64_t>(n, 1));
    mean.photometric_error *= k, mean.lr_consistency *= k, mean.density *= k;
    t += photometric_row("**mean of " + std::to_string(n) + "**", r.backend, mean, ms * k);
  }
  return t;
}

void write_maps(const EvalSettings& s, const std::string& backend, const std::string& pair, const cv::Mat& disparity,
                const cv::Mat& gt) {
  if (s.out.empty()) return;
  const fs::path dir = fs::path(s.out) / "error_maps" / backend;
  fs::create_directories(dir);
  std::string stem = pair;
  std::replace(stem.begin(), stem.end(), '/', '_');
  if (gt.empty()) {
    write_image((dir / (stem + "_disparity.png")).string(), colorize_disparity(disparity));
    return;
  }
  write_image((dir / (stem + "_error.png")).string(), colorize_disparity_error(disparity, gt));
  write_image((dir / (stem + "_disparity.png")).string(), colorize_disparity(disparity, finite_quantile(gt, 0.99)));
}

void score_with_truth(const StereoDatasetSample& sample, const cv::Mat& disparity, BackendResult& r, PairResult& p) {
  const auto pred = tensor_of(disparity), gt = tensor_of(sample.disparity);
  const auto has_truth = torch::isfinite(gt);
  p.all = r.all.add(pred, gt, has_truth);
  if (!sample.nonocc.empty()) {
    p.has_nonocc = true;
    p.nonocc = r.nonocc.add(pred, gt, has_truth & (tensor_of(sample.nonocc) > 0));
  }
  std::cerr << std::fixed << std::setprecision(2) << "  " << r.backend << " " << p.pair << ": bad-2 " << p.all.bad_2
            << "%, EPE " << p.all.epe << " px, scale " << std::setprecision(3) << p.scale << ", "
            << std::setprecision(0) << p.ms << " ms\n";
}

// The right view's disparity comes from matching the mirrored pair (mirrored right as the left view).
PhotometricMetrics score_without_truth(StereoMatcher& matcher, const EvalSettings& s, const StereoDatasetSample& sample,
                                       const cv::Mat& disparity) {
  cv::Mat left_mirror, right_mirror, right_disparity;
  cv::flip(sample.right, left_mirror, 1);
  cv::flip(sample.left, right_mirror, 1);
  cv::flip(match_input_range(matcher, left_mirror, right_mirror, s.options, s.scale).result.disparity, right_disparity,
           1);
  const auto m = photometric_metrics(tensor_of(to_grey8(sample.left)), tensor_of(to_grey8(sample.right)),
                                     tensor_of(disparity), tensor_of(right_disparity));
  std::cerr << std::fixed << std::setprecision(2) << "  " << sample.name << ": photometric error "
            << m.photometric_error << ", LR consistency " << m.lr_consistency << "%, density " << 100.0 * m.density
            << "%\n";
  return m;
}

void evaluate_backend(const EvalSettings& s, const std::vector<StereoDatasetEntry>& entries, BackendResult& r) {
  MatcherSpec spec = s.spec;
  spec.backend = r.kind;
  spec.model = r.model;
  if (r.kind != "mlg") spec.config.clear();
  const auto matcher = create_matcher(spec);
  r.label = matcher->name();
  for (const auto& entry : entries) {
    const auto sample = read_stereo_sample(entry);
    const auto start = std::chrono::steady_clock::now();
    const auto match = match_input_range(*matcher, sample.left, sample.right, s.options, s.scale);
    const auto& result = match.result;
    PairResult p;
    p.pair = entry.name;
    p.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    p.scale = match.scale;
    p.has_truth = !sample.disparity.empty();
    if (p.has_truth) {
      score_with_truth(sample, result.disparity, r, p);
      write_maps(s, r.backend, entry.name, result.disparity, sample.disparity);
    } else {
      p.photometric = score_without_truth(*matcher, s, sample, result.disparity);
      write_maps(s, r.backend, entry.name, result.disparity, cv::Mat());
    }
    r.pairs.push_back(p);
  }
}

JsonValue results_json(const EvalSettings& s, const std::vector<BackendResult>& results) {
  JsonValue j = JsonValue::object();
  j["dataset"] = to_string(s.kind);
  j["root"] = s.root;
  j["iterations"] = static_cast<int64_t>(s.options.iterations);
  j["max_disparity"] = static_cast<int64_t>(s.options.max_disparity);
  j["holes_are_errors"] = s.holes_are_errors;
  JsonValue backends = JsonValue::object();
  for (const auto& r : results) {
    JsonValue b = JsonValue::object();
    b["matcher"] = r.label;
    b["mean"] = metrics_json(r.all.mean_per_pair());
    b["pixel_weighted"] = metrics_json(r.all.pixel_weighted());
    if (r.nonocc.pairs() > 0) b["mean_nonocc"] = metrics_json(r.nonocc.mean_per_pair());
    JsonValue pairs = JsonValue::array();
    for (const auto& p : r.pairs) {
      JsonValue pj = JsonValue::object();
      pj["pair"] = p.pair;
      if (p.has_truth) {
        pj["all"] = metrics_json(p.all);
        if (p.has_nonocc) pj["nonocc"] = metrics_json(p.nonocc);
      } else {
        pj["photometric_error"] = p.photometric.photometric_error;
        pj["lr_consistency"] = p.photometric.lr_consistency;
        pj["density"] = p.photometric.density;
      }
      pj["ms"] = p.ms;
      pj["scale"] = p.scale;
      pairs.push_back(pj);
    }
    b["pairs"] = pairs;
    backends[r.backend] = b;
  }
  j["backends"] = backends;
  return j;
}

int run(const EvalSettings& s) {
  const auto entries = select_pairs(s);
  std::vector<BackendResult> results;
  for (const auto& backend : s.backends) {
    // Several mlg model files: one column each, so that models are compared in one run on the same pairs.
    const auto models = split_list(s.spec.model, ',');
    const bool several = backend == "mlg" && models.size() > 1;
    for (const auto& model : several ? models : std::vector<std::string>{backend == "sgbm" ? "" : s.spec.model}) {
      results.emplace_back(s.holes_are_errors);
      BackendResult& r = results.back();
      r.kind = backend;
      r.model = model;
      r.backend = several ? "mlg:" + fs::path(model).stem().string() : backend;
      std::cerr << "evaluating " << r.backend << " on " << entries.size() << " " << to_string(s.kind) << " pairs\n";
      evaluate_backend(s, entries, r);
    }
  }
  std::string md = "# " + to_string(s.kind) + " (" + s.root + "), " + std::to_string(s.options.iterations) +
                   " iterations, max disparity " + std::to_string(s.options.max_disparity) + " input px, scale " +
                   (s.scale == kAutomaticScale ? std::string("auto") : std::to_string(s.scale)) + "\n\n";
  for (const auto& r : results) md += "- " + r.backend + ": " + r.label + "\n";
  const auto& first = results.front().pairs;
  const bool any_truth = std::any_of(first.begin(), first.end(), [](const PairResult& p) { return p.has_truth; });
  const bool any_without = std::any_of(first.begin(), first.end(), [](const PairResult& p) { return !p.has_truth; });
  if (any_truth) {
    md += std::string("\n## All pixels with ground truth") + (s.holes_are_errors ? " (holes count as errors)" : "") +
          "\n\n" + table(results, false);
  }
  if (results.front().nonocc.pairs() > 0) md += "\n## Non-occluded pixels\n\n" + table(results, true);
  if (any_without) md += "\n## Pairs without ground truth\n\n" + photometric_table(results);
  std::cout << md;
  if (!s.out.empty()) {
    fs::create_directories(s.out);
    const auto md_path = (fs::path(s.out) / "results.md").string();
    std::ofstream(md_path) << md;
    save_json_file((fs::path(s.out) / "results.json").string(), results_json(s, results));
    std::cerr << "wrote " << md_path << ", results.json and error_maps/ in " << s.out << "\n";
  }
  return 0;
}

}  // namespace

int run_eval_command(int argc, char** argv) {
  return cli::run_command("eval", parser(), usage(), argc, argv,
                          [](const cli::ParsedArgs& a) { return run(read_settings(a)); });
}

}  // namespace mlg_stereo
