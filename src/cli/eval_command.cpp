// `mlg_stereo eval`: runs one or more backends over a dataset with ground truth and reports the Middlebury and
// KITTI metrics per pair and on average, as Markdown and JSON tables side by side, with colour error maps.
#include <algorithm>
#include <map>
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
#include "mlg_stereo/matchers/frame_pipeline.hpp"
#include "mlg_stereo/matchers/sgbm_matcher.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/matchers/stereo_stream.hpp"
#include "mlg_stereo/cli/eval_report.hpp"
#include "mlg_stereo/evaluation/hole_filling.hpp"
#include "mlg_stereo/evaluation/metrics.hpp"
#include "mlg_stereo/evaluation/photometric_metrics.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;
using cli::UsageError;
using cli::ValueError;

std::vector<cli::OptionSpec> options() {
  std::vector<cli::OptionSpec> o{
      {"dataset", "KIND", "middlebury2001 | middeval3 | sceneflow | kitti2012 | kitti2015 | eth3d | sequence (required)"},
      {"root", "DIR", "dataset folder (required)"},
      {"backend", "LIST", "comma-separated backends run side by side (default mlg,sgbm)"},
      {"model", "FILE", "mlg weights (default: the shipped model), or a comma-separated list: one mlg column per "
                        "file, named mlg:<file stem>; torchscript: the .pt file"},
      {"config", "NAME", "mlg with random weights of this configuration (plumbing checks only)"},
      {"pairs", "LIST", "comma-separated pair names to evaluate (default: all)"},
      {"limit", "N", "evaluate the first N pairs only"},
      {"out", "DIR", "write results.md, results.json and error_maps/BACKEND/PAIR_{error,disparity}.png"},
      {"device", "DEV", "cpu (default) | cuda | cuda:N"},
      cli::precision_option(),
      cli::sgbm_preset_option(),
      cli::fusion_sgbm_preset_option(),
      {"sgbm-presets", "LIST", "the SGBM presets scored beside the backends, each with its filled and network-filled "
                               "baselines; the first gives the pixels SGBM answers (default opencv,stereo_image_proc)"},
      {"threads", "N", "CPU threads, 0 = all cores (default)"},
      {"holes-not-errors", "", "bad-x over predicted pixels only (default: holes count as errors)"},
      {"help", "", "show this help"},
  };
  // The per-frame settings. Without --max-disp each pair gets its own range (see the usage); --warm-start:
  // sequence mode, the pairs in name order are one stream (frames 0.1 s apart), each backend starting a frame
  // from its previous result as the node does.
  const auto frame = cli::frame_setting_options(cli::SettingDefaults::CommandLine);
  o.insert(o.begin() + 5, frame.begin(), frame.end());  // after --config
  return o;
}

const cli::ArgParser& parser() {
  static const cli::ArgParser p(options());
  return p;
}

std::string usage() {
  return "usage: mlg_stereo eval --dataset KIND --root DIR [--backend mlg,sgbm] [options]\n\n"
         "Range: without --max-disp every backend gets each pair's own range: a middeval3 scene's calib.txt ndisp, else\n"
         "middlebury2001 32, kitti2012/kitti2015/sceneflow 192, others width/8; multiple of 16, below the width.\n"
         "Metrics: EPE (px, predicted pixels), bad 0.5/1/2/3 (% > x px), D1 (% > 3 px and > 5%), density, on\n"
         "all pixels with ground truth, non-occluded ones where the dataset has masks, and the pixels SGBM (the\n"
         "first of --sgbm-presets, same range) answers. SGBM columns: 'sgbm' (stereo_image_proc's parameters) and\n"
         "'sgbm-opencv' (OpenCV's recommended ones); baselines beside the backends for each: 'NAME filled' (holes\n"
         "filled from the background, as the KITTI devkit does) and 'NAME+BACKEND' (SGBM where it answers, the\n"
         "backend elsewhere). Error maps:\n"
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
  MatchOptions options;  // options.warm_start (--warm-start): the pairs are the frames of one stream
  std::vector<std::string> sgbm_presets;  // the first is the reference: the pixels SGBM answers
  bool holes_are_errors = true;
  bool range_given = false;  // --max-disp; otherwise each pair gets its set's range (evaluation_disparity_range)
};

EvalSettings read_settings(const cli::ParsedArgs& a) {
  if (!a.positional.empty()) throw UsageError("unexpected argument '" + a.positional.front() + "'");
  a.require({"dataset", "root"});
  EvalSettings s;
  s.kind = cli::dataset_kind_value(a, "");
  s.root = a.value("root");
  s.out = a.value("out");
  s.backends = cli::list_value(a, "backend", "mlg,sgbm", matcher_backends(), matcher_backends_text());
  s.pairs = split_list(a.value("pairs"), ',');
  s.limit = a.int_value("limit", -1, 1, 1000000);
  if (a.has("model") && a.has("config")) throw UsageError("give --model or --config, not both");
  s.spec.model = a.value("model");
  s.spec.config = a.value("config");
  s.spec.device = cli::device_value(a);
  s.spec.precision = cli::precision_value(a, s.spec.device);
  s.spec.num_threads = a.int_value("threads", 0, 0, 1024);
  s.spec.sgbm_preset = cli::sgbm_preset_value(a);
  s.spec.fusion_sgbm_preset = cli::fusion_sgbm_preset_value(a);
  s.sgbm_presets =
      cli::list_value(a, "sgbm-presets", "opencv,stereo_image_proc", sgbm_preset_names(), sgbm_preset_names_text());
  s.options = MatchOptions(cli::frame_setting_values(a, cli::SettingDefaults::CommandLine));
  s.range_given = a.has("max-disp");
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

// The column name of an SGBM preset: "sgbm" for stereo_image_proc's (the familiar one), "sgbm-NAME" else.
std::string sgbm_column(const std::string& preset) {
  return preset == kDefaultSgbmPreset ? std::string("sgbm") : "sgbm-" + preset;
}

// A backend column with the matcher that fills it.
struct BackendColumn {
  EvalColumn column;
  std::string kind, model;  // what create_matcher gets: mlg | sgbm | torchscript, and the model file
  std::string preset;       // sgbm columns: the preset (index into the references)
  std::unique_ptr<StereoMatcher> matcher;
  std::unique_ptr<StereoStream> stream;  // --warm-start only
  BackendColumn(bool holes, std::string name, std::string kind_, std::string model_)
      : column(holes), kind(std::move(kind_)), model(std::move(model_)) {
    column.name = std::move(name);
  }
};

std::vector<BackendColumn> make_columns(const EvalSettings& s) {
  std::vector<BackendColumn> columns;
  for (const auto& backend : s.backends) {
    // Several mlg model files: one column each, so that models are compared in one run on the same pairs.
    const auto models = split_list(s.spec.model, ',');
    const bool several = backend == "mlg" && models.size() > 1;
    if (backend == "sgbm") {  // one column per preset, matched once per pair as the references
      for (const auto& preset : s.sgbm_presets) {
        columns.emplace_back(s.holes_are_errors, sgbm_column(preset), backend, "");
        columns.back().preset = preset;
        columns.back().column.description = "SGBM, preset " + preset;
      }
      continue;
    }
    for (const auto& model : several ? models : std::vector<std::string>{s.spec.model}) {
      columns.emplace_back(s.holes_are_errors, several ? "mlg:" + fs::path(model).stem().string() : backend,
                           backend, model);
      MatcherSpec spec = s.spec;
      spec.backend = backend;
      spec.model = model;
      if (backend != "mlg") spec.config.clear();
      columns.back().matcher = create_matcher(spec);
      if (s.options.warm_start) columns.back().stream = std::make_unique<StereoStream>();
      columns.back().column.description = columns.back().matcher->name();
    }
  }
  return columns;
}

void write_maps(const EvalSettings& s, const std::string& column, const std::string& pair, const cv::Mat& disparity,
                const cv::Mat& gt) {
  if (s.out.empty()) return;
  std::string folder = column;
  std::replace(folder.begin(), folder.end(), ' ', '_');
  const fs::path dir = fs::path(s.out) / "error_maps" / folder;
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

// One pair's ground truth as the three pixel sets it is scored on.
struct Truth {
  torch::Tensor gt, has_truth, nonocc, sgbm_answers;  // nonocc undefined when the dataset has no mask
};

Truth truth_of(const StereoDatasetSample& sample, const cv::Mat& sgbm_disparity) {
  Truth t;
  t.gt = tensor_of(sample.disparity);
  t.has_truth = torch::isfinite(t.gt);
  if (!sample.nonocc.empty()) t.nonocc = t.has_truth & (tensor_of(sample.nonocc) > 0);
  t.sgbm_answers = t.has_truth & torch::isfinite(tensor_of(sgbm_disparity));
  return t;
}

void score_with_truth(const Truth& t, const cv::Mat& disparity, EvalPairResult& p) {
  const auto pred = tensor_of(disparity);
  p.has_truth = true;
  p.all_counts = count_disparity_errors(pred, t.gt, t.has_truth);
  if (t.nonocc.defined()) p.has_nonocc = true, p.nonocc_counts = count_disparity_errors(pred, t.gt, t.nonocc);
  p.sgbm_answers_counts = count_disparity_errors(pred, t.gt, t.sgbm_answers);
}

// The right view's disparity comes from matching the mirrored pair (mirrored right as the left view).
PhotometricMetrics score_without_truth(StereoMatcher& matcher, const EvalSettings& s, const MatchOptions& options,
                                       const StereoDatasetSample& sample, const cv::Mat& disparity) {
  cv::Mat left_mirror, right_mirror, right_disparity;
  cv::flip(sample.right, left_mirror, 1);
  cv::flip(sample.left, right_mirror, 1);
  cv::flip(match_frame(matcher, left_mirror, right_mirror, options).match.result.disparity, right_disparity, 1);
  return photometric_metrics(tensor_of(to_grey8(sample.left)), tensor_of(to_grey8(sample.right)), tensor_of(disparity),
                             tensor_of(right_disparity));
}

struct Matched {
  cv::Mat disparity;
  double ms = 0, scale = 1;
};

size_t preset_index(const EvalSettings& s, const std::string& preset) {
  return static_cast<size_t>(std::find(s.sgbm_presets.begin(), s.sgbm_presets.end(), preset) - s.sgbm_presets.begin());
}

// With a stream: the frame at `stamp_s` of it (warm where the stream is continuous).
Matched run_matcher(StereoMatcher& matcher, const StereoDatasetSample& sample, const MatchOptions& options,
                    StereoStream* stream = nullptr, double stamp_s = 0) {
  const auto start = std::chrono::steady_clock::now();
  const StreamStep step = match_frame(matcher, sample.left, sample.right, options, StreamContext{stream, stamp_s, ""});
  if (stream) {
    std::cerr << "  " << sample.name << ": " << (step.warm ? "warm" : "cold (" + step.cold_reason + ")") << ", "
              << step.match.result.iterations_used << " iterations\n";
  }
  const ScaledMatch& match = step.match;
  Matched m;
  m.disparity = match.result.disparity;
  m.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  m.scale = match.scale;
  return m;
}

void log_pair(const std::string& column, const EvalPairResult& p) {
  std::cerr << std::fixed << std::setprecision(2) << "  " << column << " " << p.pair << " (range " << p.range << "): ";
  if (p.has_truth) {
    const auto m = finalize_metrics(p.all_counts), a = finalize_metrics(p.sgbm_answers_counts);
    std::cerr << "bad-2 " << m.bad_2 << "%, EPE " << m.epe << " px; where SGBM answers bad-2 " << a.bad_2 << "%";
  } else {
    std::cerr << "photometric error " << p.photometric.photometric_error << ", LR consistency "
              << p.photometric.lr_consistency << "%";
  }
  std::cerr << ", scale " << std::setprecision(3) << p.scale << ", " << std::setprecision(0) << p.ms << " ms\n";
}

// Baselines for pairs with ground truth, from SGBM's result: its holes filled as the KITTI devkit fills
// them, and filled by each network column's estimate.
// Per preset (in --sgbm-presets order): "NAME filled", then "NAME+BACKEND" for each non-SGBM backend.
std::vector<EvalColumn> make_baselines(const EvalSettings& s, const std::vector<BackendColumn>& backends) {
  std::vector<EvalColumn> out;
  for (const auto& preset : s.sgbm_presets) {
    const std::string name = sgbm_column(preset);
    out.emplace_back(s.holes_are_errors);
    out.back().name = name + " filled";
    out.back().baseline = true;
    out.back().description = "SGBM (" + preset + "), holes filled from the background (KITTI devkit interpolation)";
    for (const auto& b : backends) {
      if (b.kind == "sgbm") continue;
      out.emplace_back(s.holes_are_errors);
      out.back().name = name + "+" + b.column.name;
      out.back().baseline = true;
      out.back().description = "SGBM (" + preset + ") where it answers, " + b.column.name + " elsewhere";
    }
  }
  return out;
}

cv::Mat filled_from_background(const cv::Mat& disparity) {
  cv::Mat out = disparity.clone();
  fill_holes_from_background(out.ptr<float>(), out.cols, out.rows);
  return out;
}

cv::Mat filled_from(const cv::Mat& disparity, const cv::Mat& fallback) {
  cv::Mat out = disparity.clone();
  fill_holes_from(out.ptr<float>(), fallback.ptr<float>(), static_cast<int64_t>(out.total()));
  return out;
}

void evaluate_pair(const EvalSettings& s, const StereoDatasetEntry& entry, double stamp_s,
                   const std::vector<std::unique_ptr<StereoMatcher>>& sgbm, std::vector<BackendColumn>& backends,
                   std::vector<EvalColumn>& baselines) {
  const auto sample = read_stereo_sample(entry);
  MatchOptions options = s.options;
  if (!s.range_given) options.max_disparity = evaluation_disparity_range(entry, sample.left.cols);
  // SGBM at the pair's range, each preset: a column of its own when asked for, the baselines, and the first
  // preset's the reference pixel set.
  MatchOptions at_input_scale = options;  // SGBM at the input's resolution, whatever --scale says
  at_input_scale.input_scale = kAutomaticScale;
  std::map<std::string, Matched> references;
  for (size_t i = 0; i < sgbm.size(); ++i) references[s.sgbm_presets[i]] = run_matcher(*sgbm[i], sample, at_input_scale);
  const Matched& reference = references.at(s.sgbm_presets.front());
  const bool has_truth = !sample.disparity.empty();
  Truth truth;
  if (has_truth) truth = truth_of(sample, reference.disparity);
  std::vector<Matched> matched;
  for (auto& b : backends) {
    matched.push_back(b.kind == "sgbm" ? references.at(b.preset)
                                       : run_matcher(*b.matcher, sample, options, b.stream.get(), stamp_s));
    EvalPairResult p;
    p.pair = entry.name;
    p.range = options.max_disparity;
    p.ms = matched.back().ms;
    p.scale = matched.back().scale;
    if (has_truth) {
      score_with_truth(truth, matched.back().disparity, p);
    } else {
      StereoMatcher& matcher = b.kind == "sgbm" ? *sgbm[preset_index(s, b.preset)] : *b.matcher;
      p.photometric = score_without_truth(matcher, s, b.kind == "sgbm" ? at_input_scale : options, sample,
                                          matched.back().disparity);
    }
    log_pair(b.column.name, p);
    write_maps(s, b.column.name, entry.name, matched.back().disparity, sample.disparity);
    b.column.add(p);
  }
  if (!has_truth) {
    for (auto& c : baselines) {  // keeps the columns' pairs aligned; baselines are not reported without truth
      EvalPairResult p;
      p.pair = entry.name;
      p.range = options.max_disparity;
      c.add(p);
    }
    return;
  }
  auto score_baseline = [&](EvalColumn& c, const cv::Mat& d, double ms) {
    EvalPairResult p;
    p.pair = entry.name;
    p.range = options.max_disparity;
    p.ms = ms;
    score_with_truth(truth, d, p);
    log_pair(c.name, p);
    write_maps(s, c.name, entry.name, d, sample.disparity);
    c.add(p);
  };
  // In make_baselines' order: per preset "NAME filled", then one per non-SGBM backend.
  size_t next = 0;
  for (const auto& preset : s.sgbm_presets) {
    const Matched& r = references.at(preset);
    score_baseline(baselines[next++], filled_from_background(r.disparity), r.ms);
    for (size_t i = 0; i < backends.size(); ++i) {
      if (backends[i].kind == "sgbm") continue;
      score_baseline(baselines[next++], filled_from(r.disparity, matched[i].disparity), r.ms + matched[i].ms);
    }
  }
}

int run(const EvalSettings& s) {
  const auto entries = select_pairs(s);
  auto backends = make_columns(s);
  auto baselines = make_baselines(s, backends);
  std::vector<std::unique_ptr<StereoMatcher>> sgbm;  // one per preset, in --sgbm-presets order
  for (const auto& preset : s.sgbm_presets) {
    MatcherSpec sgbm_spec;
    sgbm_spec.backend = "sgbm";
    sgbm_spec.sgbm_preset = preset;
    sgbm.push_back(create_matcher(sgbm_spec));
  }
  std::cerr << "evaluating " << backends.size() << " backend(s) on " << entries.size() << " " << to_string(s.kind)
            << " pairs\n";
  for (size_t i = 0; i < entries.size(); ++i) evaluate_pair(s, entries[i], 0.1 * i, sgbm, backends, baselines);

  std::vector<EvalColumn> columns;
  for (auto& b : backends) columns.push_back(std::move(b.column));
  const bool any_truth = std::any_of(columns.front().pairs.begin(), columns.front().pairs.end(),
                                     [](const EvalPairResult& p) { return p.has_truth; });
  if (any_truth) columns.insert(columns.end(), baselines.begin(), baselines.end());
  EvalReportHeader header;
  header.dataset = to_string(s.kind);
  header.root = s.root;
  header.iterations = s.options.iterations;
  header.given_range = s.range_given ? s.options.max_disparity : 0;
  header.scale = s.options.input_scale == kAutomaticScale ? std::string("auto") : std::to_string(s.options.input_scale);
  header.settings = s.options;
  header.sgbm_reference = s.sgbm_presets.front();
  header.holes_are_errors = s.holes_are_errors;
  const std::string md = eval_markdown(header, columns);
  std::cout << md;
  if (!s.out.empty()) {
    fs::create_directories(s.out);
    const auto md_path = (fs::path(s.out) / "results.md").string();
    std::ofstream(md_path) << md;
    save_json_file((fs::path(s.out) / "results.json").string(), eval_json(header, columns));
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
