// `mlg_stereo train`: trains MLG-Stereo on generated scenes (and, with OpenCV, dataset folders and unlabelled
// real pairs), with checkpoints that resume exactly, a progress line, a CSV log and a summary. libtorch only
// without OpenCV. This file makes the trainer, new or resumed; the pieces live beside it: train_options
// (command line), train_data (sample sources, recorded folders), train_loop (the run), train_outputs (files).
#include <ATen/Parallel.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "mlg_stereo/common/cpu_threads.hpp"
#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/distillation.hpp"
#include "mlg_stereo/training/trainer.hpp"
#include "train_data.hpp"
#include "train_loop.hpp"
#include "train_options.hpp"
#include "train_outputs.hpp"

namespace mlg_stereo {
namespace train_cli {
namespace {

namespace fs = std::filesystem;
using cli::UsageError;

// The teacher the options name (loaded from the path they record), or none.
MlgStereo teacher_of(const TrainerOptions& o) {
  if (o.teacher.empty()) return MlgStereo{nullptr};
  auto teacher = load_model(expand_home(o.teacher)).model;
  std::cout << "teacher " << o.teacher << " (" << teacher->config().name << "), " << o.teacher_iterations
            << " iterations, weight " << o.teacher_weight << "\n";
  return teacher;
}

// --config C --init-model M: configuration C from random weights, then every tensor of M that fits.
MlgStereo initial_model(const cli::ParsedArgs& a, const TrainerOptions& options) {
  if (!a.has("init-model")) return create_model(load_builtin_config(a.value("config", "tiny")), options.seed);
  auto source = load_model(a.value("init-model")).model;
  if (!a.has("config")) return source;
  auto model = create_model(load_builtin_config(a.value("config")), options.seed);
  const auto t = copy_overlapping_weights(model, source);
  std::cout << "initialised " << model->config().name << " from " << a.value("init-model") << ": " << t.copied
            << " tensors copied, " << t.sliced << " sliced to fit, " << t.kept << " without a fitting source\n";
  return model;
}

std::unique_ptr<Trainer> make_trainer(const cli::ParsedArgs& a, const RunControl& c, std::string& data) {
  if (a.flag("resume")) {
    reject_options_fixed_on_resume(a);
    const auto path = checkpoint_path(c.output);
    if (!fs::exists(path)) throw std::runtime_error(path + ": no checkpoint to resume from");
    const auto info = read_checkpoint_info(path);
    auto options = trainer_options_from_json(info.options_json, path);
    if (a.has("steps")) {
      // A longer (or shorter) schedule from here on: the learning rate curve changes, so say so.
      options.total_steps = schedule_steps(a);
      std::cout << "note: schedule length changed to " << options.total_steps
                << " steps; the run no longer equals an uninterrupted one\n";
    }
    auto model = MlgStereo(model_config_from_json(info.config_json, path));
    auto source = make_data(options);
    data = describe_data(*source, options);
    auto trainer = std::make_unique<Trainer>(model, options, source, teacher_of(options));
    trainer->load_checkpoint(path);
    std::cout << "resuming " << path << " at step " << trainer->next_step() << "\n";
    return trainer;
  }
  auto options = options_from_args(a);
  make_paths_portable(options);  // what the checkpoint, model file and summary record
  MlgStereo model = initial_model(a, options);
  if (a.has("dinov2")) import_dinov2_backbone(model, a.value("dinov2"));
  auto source = make_data(options);
  data = describe_data(*source, options);
  return std::make_unique<Trainer>(model, options, source, teacher_of(options));
}

int run(const cli::ParsedArgs& a) {
  if (!a.positional.empty()) throw UsageError("unexpected argument '" + a.positional.front() + "'");
  a.require({"output"});
  const RunControl c = control_from_args(a);
  configure_cpu_runtime(c.threads);
  std::error_code ec;
  fs::create_directories(c.output, ec);
  if (!fs::is_directory(c.output)) throw std::runtime_error("cannot create output folder " + c.output);
  if (!a.flag("resume") && fs::exists(checkpoint_path(c.output))) {
    throw std::runtime_error(checkpoint_path(c.output) + " exists: pass --resume to continue it, or another --output");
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
}  // namespace train_cli

int run_train_command(int argc, char** argv) {
  return cli::run_command("train", train_cli::parser(), train_cli::usage(), argc, argv, train_cli::run);
}

}  // namespace mlg_stereo
