// `mlg_stereo train`'s options: parsed and checked here, ranges from common/setting_ranges.hpp.
#include "train_options.hpp"

#include <tuple>

#include "mlg_stereo/common/setting_ranges.hpp"

namespace mlg_stereo::train_cli {
namespace {

using cli::UsageError;
using cli::ValueError;

std::pair<int64_t, int64_t> size_value(const cli::ParsedArgs& a, const std::string& name, int64_t w, int64_t h) {
  return a.has(name) ? cli::parse_size(name, a.value(name), 64, 100000) : std::make_pair(w, h);
}

// Options a resumed run takes from its checkpoint; giving them again would train something else.
const char* const kFixedOnResume[] = {"config", "init-model", "dinov2", "batch", "crop", "scene", "scene-max-disp",
                                      "dataset", "realistic-scenes", "textures", "unlabelled", "self-weight", "jpeg", "warm-start", "teacher", "teacher-iters", "teacher-weight", "iters", "max-disp", "lr", "weight-decay", "clip", "gamma",
                                      "literal-gamma", "no-freeze-bn", "backbone-blocks", "no-augment", "device",
                                      "precision", "seed"};

}  // namespace

const cli::ArgParser& parser() {
  static const cli::ArgParser p({
      {"output", "DIR", "run folder: checkpoint.safetensors, model.safetensors, train_log.csv (required)"},
      {"config", "NAME", "configuration to train from random weights (default tiny)"},
      {"init-model", "FILE", "start from the weights of a model file instead (fine-tuning); with --config, a "
                             "configuration of the same architecture takes each tensor of the file that fits "
                             "(whole, or its leading block where the configuration is narrower)"},
      {"dinov2", "FILE", "DINOv2 checkpoint (official .pth or Hugging Face .safetensors) for the backbone"},
      {"resume", "", "continue the run in --output from its checkpoint (its options apply; --steps may extend it)"},
      {"steps", "N", "schedule length in steps (default 1000)"},
      {"stop-after", "N", "stop after N steps of this invocation (checkpointed), to train in stages"},
      {"max-minutes", "M", "stop (checkpointed) once this many minutes have passed"},
      {"max-skipped", "N", "stop with an error after N consecutive skipped steps (no valid pixel, non-finite loss "
                           "or gradient; default 20)"},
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
      {"warm-start", "P", "share of steps that start the iterations from a previous frame's result made from the "
                          "ground truth (shifted, blurred, noisy, with holes): training for streams (default 0)"},
      {"teacher", "FILE", "distillation: this model file's disparity supervises every pair (generated and "
                          "--unlabelled alike) beside the ground truth"},
      {"teacher-iters", "N", "the teacher's iterations, " +
                                 cli::range_text(ranges::kMinIterations, ranges::kMaxIterations) + " (default 16)"},
      {"teacher-weight", "X", "weight of the teacher's loss against the ground truth's (default 1)"},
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
      {"precision", "P", "fp32 (default, and what auto means here) | bf16 (CUDA autocast)"},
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

int64_t schedule_steps(const cli::ParsedArgs& a) { return a.int_value("steps", 1000, 1, 100000000); }

TrainerOptions options_from_args(const cli::ParsedArgs& a) {
  TrainerOptions o;
  o.total_steps = schedule_steps(a);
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
  o.device = cli::device_value(a);
  // Training runs fp32 unless bf16 autocast on CUDA is asked for: no automatic choice.
  o.precision = cli::precision_value_of(a.value("precision", "fp32"), o.device);
  if (o.precision == "auto") o.precision = "fp32";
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
  o.warm_start.probability = a.double_value("warm-start", 0.0);
  if (!(o.warm_start.probability >= 0 && o.warm_start.probability <= 1)) {
    throw ValueError("--warm-start must be in 0..1, got " + a.value("warm-start"));
  }
  o.teacher = a.value("teacher");
  o.teacher_iterations = a.int_value("teacher-iters", 16, ranges::kMinIterations, ranges::kMaxIterations);
  o.teacher_weight = a.double_value("teacher-weight", 1.0);
  if (!(o.teacher_weight >= 0)) throw ValueError("--teacher-weight must be >= 0, got " + a.value("teacher-weight"));
  if ((a.has("teacher-iters") || a.has("teacher-weight")) && o.teacher.empty()) {
    throw UsageError("--teacher-iters and --teacher-weight need --teacher");
  }
  return o;
}

RunControl control_from_args(const cli::ParsedArgs& a) {
  RunControl c;
  c.output = a.value("output");
  c.stop_after = a.int_value("stop-after", -1, 1, 100000000);
  c.max_minutes = a.double_value("max-minutes", -1);
  c.max_skipped = a.int_value("max-skipped", 20, 1, 100000000);
  c.checkpoint_every = a.int_value("checkpoint-every", 100, 1, 100000000);
  c.log_every = a.int_value("log-every", 10, 1, 100000000);
  c.threads = a.int_value("threads", 0, 0, 1024);
  return c;
}

void reject_options_fixed_on_resume(const cli::ParsedArgs& a) {
  for (const char* k : kFixedOnResume) {
    if (a.has(k)) throw UsageError(std::string("--") + k + " is fixed by the checkpoint when resuming");
  }
}

}  // namespace mlg_stereo::train_cli
