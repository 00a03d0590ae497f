// `mlg_stereo train`: trains MLG-Stereo on generated scenes (and, with OpenCV, dataset folders), with
// checkpoints that resume exactly, a progress line, a CSV log and a summary. libtorch only without OpenCV.
#include <ATen/Parallel.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "mlg_stereo/common/cpu_threads.hpp"
#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/trainer.hpp"
#ifdef MLG_STEREO_HAVE_OPENCV
#include "mlg_stereo/io/dataset_samples.hpp"
#include "mlg_stereo/io/texture_bank_loader.hpp"
#endif

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;
using cli::UsageError;
using cli::ValueError;
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }

const cli::ArgParser& parser() {
  static const cli::ArgParser p({
      {"output", "DIR", "run folder: checkpoint.safetensors, model.safetensors, train_log.csv (required)"},
      {"config", "NAME", "configuration to train from random weights (default tiny)"},
      {"init-model", "FILE", "start from the weights of a model file instead (fine-tuning)"},
      {"dinov2", "FILE", "DINOv2 checkpoint (official .pth or Hugging Face .safetensors) for the backbone"},
      {"resume", "", "continue the run in --output from its checkpoint (its options apply; --steps may extend it)"},
      {"steps", "N", "schedule length in steps (default 1000)"},
      {"stop-after", "N", "stop after N steps of this invocation (checkpointed), to train in stages"},
      {"max-minutes", "M", "stop (checkpointed) once this many minutes have passed"},
      {"batch", "N", "pairs per step (default 2)"},
      {"crop", "WxH", "training crop (default 256x128)"},
      {"scene", "WxH", "generated scene size before scaling and cropping (default 320x160)"},
      {"scene-max-disp", "D", "largest generated disparity, px (default 64)"},
      {"dataset", "KIND:ROOT", "also train on a dataset folder (repeatable; needs OpenCV)", true},
      {"realistic-scenes", "", "ground planes, far backgrounds, varied ranges, low light, grey views, more objects"},
      {"textures", "DIR", "photo texture folder for --realistic-scenes (repeatable; needs OpenCV; "
                          "scripts/prepare_textures.sh makes one)", true},
      {"unlabelled", "KIND:ROOT[@A..B]", "real pairs without ground truth, trained self-supervised (photometric, "
                                          "smoothness, left-right), names A..B only (repeatable; needs OpenCV)", true},
      {"self-weight", "X", "weight of the self-supervised loss against the supervised one (default 40)"},
      {"jpeg", "P", "share of pairs given JPEG artefacts, quality 30-95 (default 0)"},
      {"iters", "N", "refinement iterations while training, " +
                         cli::range_text(ranges::kMinIterations, ranges::kMaxIterations) + " (default 22)"},
      {"max-disp", "D", "network disparity range while training, " + cli::network_disparity_help() +
                            " (default 192); the loss covers the same range"},
      {"lr", "X", "peak learning rate (default 2e-4)"},
      {"weight-decay", "X", "AdamW weight decay (default 1e-5)"},
      {"clip", "X", "gradient-norm clip (default 1.0)"},
      {"gamma", "X", "iteration loss decay (default 0.9)"},
      {"literal-gamma", "", "use gamma^(N-n) as the papers write it, not the code's gamma^(15/(N-1))"},
      {"no-freeze-bn", "", "let BatchNorm statistics update (default: frozen, as IGEV)"},
      {"backbone-blocks", "N", "trainable last ViT blocks (default: the configuration's)"},
      {"no-augment", "", "no spatial or colour augmentation"},
      {"device", "DEV", "cpu (default) | cuda | cuda:N"},
      {"precision", "P", "fp32 (default) | bf16 (CUDA autocast)"},
      {"threads", "N", "CPU threads (default: all cores)"},
      {"seed", "N", "seed for weights and data (default 0)"},
      {"checkpoint-every", "N", "steps between checkpoints (default 100)"},
      {"log-every", "N", "steps between progress lines when not on a terminal (default 10)"},
      {"help", "", "show this help"},
  });
  return p;
}

std::string usage() {
  return "usage: mlg_stereo train --output DIR [--config NAME | --init-model FILE | --resume] [options]\n\n"
         "Trains on procedurally generated stereo scenes with exact ground truth (plus --dataset folders).\n"
         "Ctrl-C saves a checkpoint; --resume continues exactly where the checkpoint left off.\n\noptions:\n" +
         parser().help();
}

struct RunControl {
  std::string output;
  int64_t stop_after = -1;
  double max_minutes = -1;
  int64_t checkpoint_every = 100, log_every = 10;
  int threads = 0;
};

std::pair<int64_t, int64_t> size_value(const cli::ParsedArgs& a, const std::string& name, int64_t w, int64_t h) {
  return a.has(name) ? cli::parse_size(name, a.value(name), 64, 100000) : std::make_pair(w, h);
}

TrainerOptions options_from_args(const cli::ParsedArgs& a) {
  TrainerOptions o;
  o.total_steps = a.int_value("steps", 1000, 1, 100000000);
  o.batch_size = a.int_value("batch", 2, 1, 1024);
  std::tie(o.augmentation.crop_width, o.augmentation.crop_height) = size_value(a, "crop", 256, 128);
  std::tie(o.scene_width, o.scene_height) = size_value(a, "scene", 320, 160);
  o.scene_max_disparity = a.double_value("scene-max-disp", 64);
  if (!(o.scene_max_disparity > 1)) throw ValueError("--scene-max-disp must be > 1");
  o.train_iterations = a.int_value("iters", 22, ranges::kMinIterations, ranges::kMaxIterations);
  o.max_disparity = cli::network_disparity_value(a, "max-disp", 192);  // the Trainer gives the loss this range
  o.learning_rate = a.double_value("lr", 2e-4);
  o.adamw.weight_decay = a.double_value("weight-decay", 1e-5);
  o.clip_norm = a.double_value("clip", 1.0);
  o.loss.gamma = a.double_value("gamma", 0.9);
  o.loss.literal_gamma = a.flag("literal-gamma");
  o.freeze_batchnorm = !a.flag("no-freeze-bn");
  o.trainable_backbone_blocks = a.int_value("backbone-blocks", -1, -1, 1000);
  if (a.flag("no-augment")) o.augmentation.spatial = o.augmentation.colour = false, o.augmentation.eraser_probability = 0;
  o.device = a.value("device", "cpu");
  o.precision = a.value("precision", "fp32");
  o.seed = static_cast<uint64_t>(a.int_value("seed", 0, 0, 2147483647));
  o.datasets = a.values("dataset");
  o.scene_realistic = a.flag("realistic-scenes");
  o.scene_textures = a.values("textures");
  if (!o.scene_textures.empty() && !o.scene_realistic) throw UsageError("--textures needs --realistic-scenes");
  o.unlabelled = a.values("unlabelled");
  o.self_supervised.weight = a.double_value("self-weight", o.self_supervised.weight);
  if (!(o.self_supervised.weight >= 0)) throw ValueError("--self-weight must be >= 0, got " + a.value("self-weight"));
  if (a.has("self-weight") && o.unlabelled.empty()) throw UsageError("--self-weight needs --unlabelled");
  o.augmentation.jpeg_probability = a.double_value("jpeg", 0.0);
  if (!(o.augmentation.jpeg_probability >= 0 && o.augmentation.jpeg_probability <= 1)) {
    throw ValueError("--jpeg must be in 0..1, got " + a.value("jpeg"));
  }
  return o;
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

std::string checkpoint_path(const RunControl& c) { return (fs::path(c.output) / "checkpoint.safetensors").string(); }
std::string model_path(const RunControl& c) { return (fs::path(c.output) / "model.safetensors").string(); }
std::string log_path(const RunControl& c) { return (fs::path(c.output) / "train_log.csv").string(); }

constexpr const char* kCsvHeader =
    "step,loss,loss_initial,loss_iterative,epe,learning_rate,grad_norm,valid_pixels,skipped,step_seconds,"
    "loss_self_supervised,photometric";

// Keeps the log's rows for steps before `next_step` (a resumed run rewrites the steps after its checkpoint).
void prepare_log(const std::string& path, int64_t next_step) {
  std::vector<std::string> keep{kCsvHeader};
  std::ifstream in(path);
  std::string line;
  for (bool header = true; std::getline(in, line); header = false) {
    if (header || line.empty()) continue;
    if (std::stoll(line.substr(0, line.find(','))) < next_step) keep.push_back(line);
  }
  in.close();
  std::ofstream out(path, std::ios::trunc);
  for (const auto& l : keep) out << l << '\n';
  if (!out) throw std::runtime_error("cannot write " + path);
}

std::string duration(double seconds) {
  const auto s = static_cast<int64_t>(seconds);
  std::ostringstream o;
  if (s >= 3600) o << s / 3600 << "h" << std::setw(2) << std::setfill('0') << (s % 3600) / 60 << "m";
  else o << s / 60 << "m" << std::setw(2) << std::setfill('0') << s % 60 << "s";
  return o.str();
}

struct Progress {
  bool tty = isatty(STDERR_FILENO) != 0;
  double smoothed_loss = -1, smoothed_epe = -1, smoothed_seconds = -1;

  void update(const StepStats& s) {
    auto ema = [](double& v, double x) { v = v < 0 ? x : 0.95 * v + 0.05 * x; };
    if (!s.skipped) ema(smoothed_loss, s.loss), ema(smoothed_epe, s.epe);
    ema(smoothed_seconds, s.seconds);
  }
  void print(const StepStats& s, int64_t total, int64_t last_step_of_run, bool force) const {
    if (!tty && !force) return;
    std::ostringstream line;
    const int64_t done = s.step + 1;
    const int width = 24, filled = static_cast<int>(width * done / std::max<int64_t>(total, 1));
    line << "[" << std::string(filled, '#') << std::string(width - filled, '.') << "] step " << done << "/" << total
         << std::fixed << std::setprecision(3) << " loss " << smoothed_loss << " epe " << smoothed_epe
         << std::scientific << std::setprecision(2) << " lr " << s.learning_rate << std::fixed << std::setprecision(2)
         << " " << smoothed_seconds << " s/step ETA " << duration(smoothed_seconds * double(last_step_of_run - done));
    if (s.skipped) line << " (skipped: no valid pixel or non-finite loss)";
    std::cerr << (tty ? "\r" : "") << line.str() << (tty ? "   " : "\n") << std::flush;
  }
};

void save(Trainer& trainer, const RunControl& c) {
  trainer.save_checkpoint(checkpoint_path(c));
  save_model(model_path(c), trainer.model(),
             {{"trained_steps", std::to_string(trainer.next_step())},
              {kMetaTrainedMaxDisparity, std::to_string(static_cast<int64_t>(trainer.options().scene_max_disparity))},
              {"trainer_options", trainer_options_to_json(trainer.options())}});
}

struct RunTotals {
  int64_t steps = 0;
  double seconds = 0, loss_sum = 0, epe_sum = 0;
  int64_t recent = 0;
};

void write_summary(const RunControl& c, const Trainer& t, const RunTotals& r, const std::string& data) {
  JsonValue j = JsonValue::object();
  j["next_step"] = t.next_step();
  j["total_steps"] = t.options().total_steps;
  j["steps_this_run"] = r.steps;
  j["seconds_this_run"] = r.seconds;
  j["mean_loss_last_steps"] = r.recent > 0 ? r.loss_sum / double(r.recent) : 0.0;
  j["mean_epe_last_steps"] = r.recent > 0 ? r.epe_sum / double(r.recent) : 0.0;
  j["averaged_steps"] = r.recent;
  j["threads"] = static_cast<int64_t>(at::get_num_threads());
  j["hardware_concurrency"] = static_cast<int64_t>(std::thread::hardware_concurrency());
  j["device"] = t.options().device;
  j["data"] = data;
  save_json_file((fs::path(c.output) / "summary.json").string(), j);
}

int train(Trainer& trainer, const RunControl& c, const std::string& data) {
  prepare_log(log_path(c), trainer.next_step());
  std::ofstream log(log_path(c), std::ios::app);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const auto start = Clock::now();
  const int64_t total = trainer.options().total_steps;
  const int64_t last = c.stop_after > 0 ? std::min(total, trainer.next_step() + c.stop_after) : total;
  Progress progress;
  RunTotals run;
  std::deque<std::pair<double, double>> recent;  // (loss, epe) of the last 100 steps, for the summary
  while (trainer.next_step() < last && !g_stop) {
    const StepStats s = trainer.step();
    progress.update(s);
    ++run.steps;
    if (!s.skipped) {
      recent.emplace_back(s.loss, s.epe);
      if (recent.size() > 100) recent.pop_front();
    }
    log << s.step << ',' << s.loss << ',' << s.loss_initial << ',' << s.loss_iterative << ',' << s.epe << ','
        << s.learning_rate << ',' << s.grad_norm << ',' << s.valid_pixels << ',' << int(s.skipped) << ','
        << s.seconds << ',' << s.loss_self_supervised << ',' << s.photometric << '\n' << std::flush;
    const bool at_checkpoint = trainer.next_step() % c.checkpoint_every == 0;
    progress.print(s, total, last, at_checkpoint || s.step % c.log_every == 0 || trainer.next_step() == last);
    if (at_checkpoint) save(trainer, c);
    const double minutes = std::chrono::duration<double>(Clock::now() - start).count() / 60.0;
    if (c.max_minutes > 0 && minutes >= c.max_minutes) break;
  }
  if (progress.tty) std::cerr << '\n';
  save(trainer, c);
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  for (const auto& [l, e] : recent) run.loss_sum += l, run.epe_sum += e;
  run.recent = static_cast<int64_t>(recent.size());
  write_summary(c, trainer, run, data);
  std::cout << std::fixed << std::setprecision(3) << (g_stop ? "interrupted" : "stopped") << " at step "
            << trainer.next_step() << "/" << total << " after " << run.steps << " steps in " << duration(run.seconds)
            << "; mean loss " << (run.recent ? run.loss_sum / run.recent : 0.0) << ", EPE "
            << (run.recent ? run.epe_sum / run.recent : 0.0) << " px over the last " << run.recent
            << " steps\ncheckpoint " << checkpoint_path(c) << "\nmodel " << model_path(c) << "\n";
  return g_stop ? 130 : 0;
}

RunControl control_from_args(const cli::ParsedArgs& a) {
  RunControl c;
  c.output = a.value("output");
  c.stop_after = a.int_value("stop-after", -1, 1, 100000000);
  c.max_minutes = a.double_value("max-minutes", -1);
  c.checkpoint_every = a.int_value("checkpoint-every", 100, 1, 100000000);
  c.log_every = a.int_value("log-every", 10, 1, 100000000);
  c.threads = a.int_value("threads", 0, 0, 1024);
  return c;
}

// Options a resumed run takes from its checkpoint; giving them again would train something else.
const char* const kFixedOnResume[] = {"config", "init-model", "dinov2", "batch", "crop", "scene", "scene-max-disp",
                                      "dataset", "realistic-scenes", "textures", "unlabelled", "self-weight", "jpeg", "iters", "max-disp", "lr", "weight-decay", "clip", "gamma",
                                      "literal-gamma", "no-freeze-bn", "backbone-blocks", "no-augment", "device",
                                      "precision", "seed"};

std::unique_ptr<Trainer> make_trainer(const cli::ParsedArgs& a, const RunControl& c, std::string& data) {
  if (a.flag("resume")) {
    for (const char* k : kFixedOnResume) {
      if (a.has(k)) throw UsageError(std::string("--") + k + " is fixed by the checkpoint when resuming");
    }
    const auto path = checkpoint_path(c);
    if (!fs::exists(path)) throw std::runtime_error(path + ": no checkpoint to resume from");
    const auto info = read_checkpoint_info(path);
    auto options = trainer_options_from_json(info.options_json, path);
    if (a.has("steps")) {
      // A longer (or shorter) schedule from here on: the learning rate curve changes, so say so.
      options.total_steps = a.int_value("steps", 1000, 1, 100000000);
      std::cout << "note: schedule length changed to " << options.total_steps
                << " steps; the run no longer equals an uninterrupted one\n";
    }
    auto model = MlgStereo(model_config_from_json(info.config_json, path));
    auto source = make_data(options);
    data = source->describe();
    auto trainer = std::make_unique<Trainer>(model, options, source);
    trainer->load_checkpoint(path);
    std::cout << "resuming " << path << " at step " << trainer->next_step() << "\n";
    return trainer;
  }
  if (a.has("config") && a.has("init-model")) throw UsageError("give --config or --init-model, not both");
  const auto options = options_from_args(a);
  MlgStereo model = a.has("init-model") ? load_model(a.value("init-model")).model
                                        : create_model(load_builtin_config(a.value("config", "tiny")), options.seed);
  if (a.has("dinov2")) import_dinov2_backbone(model, a.value("dinov2"));
  auto source = make_data(options);
  data = source->describe();
  return std::make_unique<Trainer>(model, options, source);
}

int run(const cli::ParsedArgs& a) {
  if (!a.positional.empty()) throw UsageError("unexpected argument '" + a.positional.front() + "'");
  a.require({"output"});
  const RunControl c = control_from_args(a);
  configure_cpu_runtime(c.threads);
  std::error_code ec;
  fs::create_directories(c.output, ec);
  if (!fs::is_directory(c.output)) throw std::runtime_error("cannot create output folder " + c.output);
  if (!a.flag("resume") && fs::exists(checkpoint_path(c))) {
    throw std::runtime_error(checkpoint_path(c) + " exists: pass --resume to continue it, or another --output");
  }
  std::string data;
  auto trainer = make_trainer(a, c, data);
  const auto& o = trainer->options();
  std::cout << "training " << trainer->model()->config().name << " (" << trainer->trainable_parameter_count()
            << " trainable parameters) on " << data << "\n  " << o.total_steps << " steps, batch " << o.batch_size
            << ", crop " << o.augmentation.crop_width << "x" << o.augmentation.crop_height << ", " << o.train_iterations
            << " iterations, lr " << o.learning_rate << ", device " << o.device << " " << o.precision << ", "
            << at::get_num_threads() << " threads\n" << std::flush;
  return train(*trainer, c, data);
}

}  // namespace

int run_train_command(int argc, char** argv) {
  return cli::run_command("train", parser(), usage(), argc, argv, run);
}

}  // namespace mlg_stereo
