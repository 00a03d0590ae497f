// `mlg_stereo train-refinement`: trains the learned full-resolution refinement on a model file's outputs and
// writes the model file with it (docs/training.md, "A learned full-resolution refinement"). The model's
// estimate of every pair is computed once, with the learned refinement off and infer's settings (its defaults,
// or the options given, e.g. the live settings' iterations), and kept in OUTPUT/estimates so that --resume
// does not compute it again. Needs OpenCV (dataset files).
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "mlg_stereo/common/cpu_threads.hpp"
#include "mlg_stereo/common/frame_settings_table.hpp"
#include "mlg_stereo/data/dataset_samples.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/pfm.hpp"
#include "mlg_stereo/io/stereo_datasets.hpp"
#include "mlg_stereo/matchers/disparity_stages.hpp"
#include "mlg_stereo/matchers/frame_pipeline.hpp"
#include "mlg_stereo/matchers/learned_refinement.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/training/refinement_trainer.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;
using cli::UsageError;
using cli::ValueError;

// The estimate pass's settings: infer's options, less the stages that run after the one trained and the
// range, which is each pair's own.
const std::vector<std::string>& estimate_setting_omissions() {
  static const std::vector<std::string> omit = {"no-learned-refinement", "sgbm-averaging", "max-disp", "warm-start"};
  return omit;
}

std::vector<cli::OptionSpec> options() {
  std::vector<cli::OptionSpec> o = {
      {"model", "FILE", "the model file whose outputs the refinement learns to correct (required)"},
      {"output", "DIR", "run folder: estimates/, checkpoint.safetensors, train_log.csv, model.safetensors "
                        "(the input model with the refinement; required)"},
      {"dataset", "KIND:ROOT", "pairs with ground truth (repeatable; at least one), e.g. middeval3:DIR from "
                               "`mlg_stereo scenes`", true},
      {"unlabelled", "KIND:ROOT[@A..B]", "real pairs without ground truth, trained by the photometric term, names "
                                          "A..B only (repeatable)", true},
      {"resume", "", "continue the run in --output from its checkpoint (give the same options)"},
      {"steps", "N", "schedule length (default 1500)"},
      {"stop-after", "N", "stop after N steps of this invocation (checkpointed)"},
      {"batch", "N", "crops with ground truth per step (default 8)"},
      {"crop", "N", "square crop side, px (default 128)"},
      {"channels", "N", "channels of the refinement's convolutions (default 32)"},
      {"fold", "N", "pixels per side folded into channels before the convolutions, 1..8 (default 2)"},
      {"sgbm-input", "", "the SGBM fusion's disparity (where it answered, its offset) as two more inputs of the refinement"},
      {"lr", "X", "peak learning rate of the one-cycle schedule (default 1e-3)"},
      {"self-weight", "X", "weight of the photometric term on --unlabelled pairs (default 20)"},
      {"seed", "N", "seed for weights and crops (default 0)"},
      {"checkpoint-every", "N", "steps between checkpoints (default 100)"},
      {"threads", "N", "CPU threads (default: all cores)"},
      {"help", "", "show this help"},
  };
  // Settings of the estimate pass (infer's defaults otherwise).
  const auto frame = cli::frame_setting_options(cli::SettingDefaults::CommandLine, {}, estimate_setting_omissions());
  o.insert(o.end() - 1, frame.begin(), frame.end());
  return o;
}

const cli::ArgParser& parser() {
  static const cli::ArgParser p(options());
  return p;
}

std::string usage() {
  return "usage: mlg_stereo train-refinement --model FILE --output DIR --dataset KIND:ROOT [...] [options]\n\n"
         "Trains the learned full-resolution refinement on the model's own outputs (its network is not changed)\n"
         "and writes OUTPUT/model.safetensors: the model with the refinement, which the mlg backend runs after\n"
         "the SGBM fusion unless --no-learned-refinement (the node's learned_refinement) turns it off.\n"
         "The estimates it corrects come from infer's settings (defaults, or --iters, --scale ... below); at a\n"
         "live setting give the frames at the size it matches (pairs matched below full size are left out).\n\noptions:\n" +
         parser().help();
}

RefinementTrainerOptions options_from_args(const cli::ParsedArgs& a) {
  RefinementTrainerOptions o;
  o.total_steps = a.int_value("steps", 1500, 1, 100000000);
  o.batch = a.int_value("batch", 8, 1, 1024);
  o.crop = a.int_value("crop", 128, 16, 4096);
  o.network.channels = a.int_value("channels", 32, 1, 1024);
  o.network.fold = a.int_value("fold", 2, 1, 8);
  o.network.sgbm_input = a.flag("sgbm-input");
  o.learning_rate = a.double_value("lr", 1e-3);
  if (!(o.learning_rate > 0)) throw ValueError("--lr must be > 0, got " + a.value("lr"));
  o.self_weight = a.double_value("self-weight", 20);
  if (!(o.self_weight >= 0)) throw ValueError("--self-weight must be >= 0, got " + a.value("self-weight"));
  o.seed = static_cast<uint64_t>(a.int_value("seed", 0, 0, 2147483647));
  return o;
}

// The model's estimate for one pair at `settings` (the learned refinement off), cached in `cache`; empty when
// the pair would be matched below full resolution (the refinement runs on the matched images, so it trains on
// those alone).
cv::Mat estimate_of(StereoMatcher& matcher, const MatchSettings& settings, const StereoDatasetEntry& entry,
                    const StereoDatasetSample& pair, const std::string& cache) {
  if (fs::exists(cache)) return read_pfm(cache);
  MatchOptions options(settings);
  options.max_disparity = evaluation_disparity_range(entry, pair.left.cols);
  const auto match = match_frame(matcher, pair.left, pair.right, options).match;  // the settings' scale (auto)
  if (match.scale < 1.0) {
    std::cerr << "warning: " << entry.left << ": matched at scale " << match.scale
              << " (range " << options.max_disparity << " px beyond the model's trained one): left out\n";
    return {};
  }
  write_pfm(cache, match.result.disparity);
  return match.result.disparity;
}

// The SGBM disparity the fusion stage computes for the pair at full size (the only size trained on), cached.
cv::Mat sgbm_of(StereoMatcher& sgbm, const StereoDatasetEntry& entry, const StereoDatasetSample& pair,
                const std::string& cache) {
  if (fs::exists(cache)) return read_pfm(cache);
  const cv::Mat d = fusion_sgbm_disparity(sgbm, to_grey8(pair.left), to_grey8(pair.right),
                                          evaluation_disparity_range(entry, pair.left.cols));
  write_pfm(cache, d);
  return d;
}

// sgbm: the fusion's SGBM where the refinement reads it, else null.
std::vector<RefinementSample> load_pairs(StereoMatcher& matcher, const MatchSettings& settings, StereoMatcher* sgbm,
                                         const std::vector<StereoDatasetEntry>& entries, bool labelled,
                                         const std::string& cache_dir, size_t* counter) {
  std::vector<RefinementSample> out;
  for (const auto& entry : entries) {
    const auto pair = read_stereo_sample(entry);
    std::ostringstream cache;
    cache << cache_dir << "/" << std::setw(5) << std::setfill('0') << (*counter)++;
    const auto estimate = estimate_of(matcher, settings, entry, pair, cache.str() + ".pfm");
    if (estimate.empty()) continue;
    RefinementSample s;
    s.name = entry.left;
    s.left = unit_grey_tensor(to_grey8(pair.left));
    s.right = unit_grey_tensor(to_grey8(pair.right));
    s.estimate = finite_or_zero(disparity_tensor(estimate));
    if (labelled) s.truth = finite_or_zero(disparity_tensor(pair.disparity));
    if (sgbm) s.sgbm = disparity_tensor(sgbm_of(*sgbm, entry, pair, cache.str() + "_sgbm.pfm"));
    out.push_back(std::move(s));
  }
  return out;
}

void log_step(std::ofstream& log, const RefinementStepReport& r) {
  log << r.step << "," << r.loss << "," << r.supervised << "," << r.input_error << "," << r.photometric << ","
      << r.learning_rate << "\n";
  log.flush();
}

int run(const cli::ParsedArgs& a) {
  if (!a.positional.empty()) throw UsageError("unexpected argument '" + a.positional.front() + "'");
  if (!a.has("model")) throw UsageError("--model is required");
  if (!a.has("output")) throw UsageError("--output is required");
  if (a.values("dataset").empty()) throw UsageError("give at least one --dataset with ground truth");
  const auto options = options_from_args(a);
  const auto output = a.value("output");
  const auto every = a.int_value("checkpoint-every", 100, 1, 100000000);
  const auto stop_after = a.int_value("stop-after", -1, 1, 100000000);
  configure_cpu_runtime(static_cast<int>(a.int_value("threads", 0, 0, 1024)));
  auto settings = cli::frame_setting_values(a, cli::SettingDefaults::CommandLine, estimate_setting_omissions());
  settings.learned_refinement = false;  // what is trained; the averaging after it stays off too
  settings.sgbm_averaging = false;
  fs::create_directories(output + "/estimates");

  MatcherSpec spec;
  spec.model = a.value("model");
  auto matcher = create_matcher(spec);
  const auto sgbm = options.network.sgbm_input ? fusion_sgbm_matcher(spec.fusion_sgbm_preset) : nullptr;
  size_t counter = 0;
  std::vector<RefinementSample> labelled, unlabelled;
  for (const auto& d : a.values("dataset")) {
    auto more = load_pairs(*matcher, settings, sgbm.get(), DatasetSamples::from_spec(d, 0).entries(), true, output + "/estimates", &counter);
    std::move(more.begin(), more.end(), std::back_inserter(labelled));
  }
  if (!a.values("unlabelled").empty()) {
    unlabelled = load_pairs(*matcher, settings, sgbm.get(), UnlabelledSamples(a.values("unlabelled"), 0).entries(), false,
                            output + "/estimates", &counter);
  }
  matcher.reset();
  std::cout << labelled.size() << " pairs with ground truth, " << unlabelled.size() << " without\n";

  RefinementTrainer trainer(options, std::move(labelled), std::move(unlabelled));
  const auto checkpoint = output + "/checkpoint.safetensors";
  if (a.flag("resume")) {
    if (!fs::exists(checkpoint)) throw std::runtime_error(checkpoint + ": no checkpoint to resume from");
    trainer.load_checkpoint(checkpoint);
    std::cout << "resuming " << checkpoint << " at step " << trainer.steps_taken() << "\n";
  }
  std::ofstream log(output + "/train_log.csv", a.flag("resume") ? std::ios::app : std::ios::trunc);
  if (!a.flag("resume")) log << "step,loss,l1_px,input_l1_px,photometric,lr\n";
  int64_t done = 0;
  while (!trainer.finished() && (stop_after < 0 || done < stop_after)) {
    const auto r = trainer.step();
    log_step(log, r);
    ++done;
    if (r.step % 100 == 0 || trainer.finished()) {
      std::cout << "step " << r.step << ": L1 " << r.supervised << " px (estimate " << r.input_error
                << " px), photometric " << r.photometric << std::endl;
    }
    if (trainer.steps_taken() % every == 0) trainer.save_checkpoint(checkpoint);
  }
  trainer.save_checkpoint(checkpoint);
  if (!trainer.finished()) {
    std::cout << "stopped at step " << trainer.steps_taken() << " (checkpointed; --resume continues)\n";
    return 0;
  }
  auto loaded = load_model(spec.model);
  auto metadata = loaded.metadata;
  metadata["refinement_trainer_options"] = refinement_trainer_options_to_json(options);
  metadata["refinement_estimate_settings"] = describe_settings(settings);
  auto network = trainer.network();
  network->eval();
  save_model(output + "/model.safetensors", loaded.model, metadata, network);
  std::cout << "wrote " << output << "/model.safetensors\n";
  return 0;
}

}  // namespace

int run_train_refinement_command(int argc, char** argv) {
  return cli::run_command("train-refinement", parser(), usage(), argc, argv, run);
}

}  // namespace mlg_stereo
