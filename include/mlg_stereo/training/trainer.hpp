// One training run of MLG-Stereo: batches drawn by step from a SampleSource and augmented, the sequence
// loss, AdamW with a one-cycle schedule and gradient clipping, frozen BatchNorm and backbone blocks. The data
// of step s depend on (seed, s) alone and the optimizer state is saved in full, so save + load + continue
// gives the weights of an uninterrupted run.
#pragma once

#include <cstdint>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "mlg_stereo/network/mlg_stereo_model.hpp"
#include "mlg_stereo/training/adamw.hpp"
#include "mlg_stereo/training/augmentation.hpp"
#include "mlg_stereo/training/one_cycle_schedule.hpp"
#include "mlg_stereo/training/sample_source.hpp"
#include "mlg_stereo/training/self_supervised_loss.hpp"
#include "mlg_stereo/training/sequence_loss.hpp"
#include "mlg_stereo/training/warm_start_augmentation.hpp"

namespace mlg_stereo {

struct TrainerOptions {
  int64_t total_steps = 1000;  // the schedule runs over total_steps + 100 (IGEV's fetch_optimizer)
  int64_t batch_size = 2;
  int64_t train_iterations = 22;
  int64_t max_disparity = 192;  // the network's disparity range while training (RunSettings)
  // loss.max_disparity is the Trainer's to set: it equals max_disparity (the loss covers the network's range).
  SequenceLossOptions loss;
  AugmentationOptions augmentation;
  double learning_rate = 2e-4;  // peak of the one-cycle schedule
  AdamWOptions adamw;
  double clip_norm = 1.0;
  bool freeze_batchnorm = true;
  int64_t trainable_backbone_blocks = -1;  // -1: the configuration's trainable_last_blocks
  std::string precision = "fp32";          // "bf16": autocast (CUDA only)
  std::string device = "cpu";
  uint64_t seed = 0;
  // Data, stored with the options so that a checkpoint alone says how to resume.
  int64_t scene_height = 160, scene_width = 320;
  double scene_min_disparity = 0.5, scene_max_disparity = 64;
  std::vector<std::string> datasets;  // "KIND:ROOT" entries mixed with the generated scenes (need OpenCV)
  bool scene_realistic = false;       // realistic_scene_options() for the generated scenes
  std::vector<std::string> scene_textures;  // photo texture folders (need OpenCV; with scene_realistic)
  // Real pairs without ground truth ("KIND:ROOT[@FIRST..LAST]", need OpenCV), mixed in turn with the rest
  // and trained by the self-supervised loss.
  std::vector<std::string> unlabelled;
  SelfSupervisedLossOptions self_supervised;
  WarmStartAugmentation warm_start;  // streams: starts like a previous frame's result (probability 0 = off)
  // Distillation (training/distillation.hpp): the model file whose disparity, teacher_iterations iterations at
  // max_disparity, supervises every pair by the sequence loss, weighted teacher_weight, beside the ground
  // truth. Empty: none. Recorded so that a checkpoint says which teacher to load; the Trainer is given it.
  std::string teacher;
  int64_t teacher_iterations = 16;
  double teacher_weight = 1.0;
};

std::string trainer_options_to_json(const TrainerOptions& options);
// Unknown keys are an error (a typo must not silently train something else); absent keys keep defaults.
TrainerOptions trainer_options_from_json(const std::string& text, const std::string& source);

struct StepStats {
  int64_t step = 0;  // the step just taken (0-based)
  double loss = 0, loss_initial = 0, loss_iterative = 0, epe = 0;
  double loss_self_supervised = 0;  // weighted; 0 when the batch has no unlabelled pair
  double photometric = 0;           // of the unlabelled pairs' last prediction (0..1 image units)
  double loss_teacher = 0;          // weighted; 0 without a teacher
  double teacher_epe = 0;           // mean |last prediction - teacher| over the teacher's valid pixels
  double learning_rate = 0, grad_norm = 0;
  int64_t valid_pixels = 0;
  bool skipped = false;     // no update: see skip_reason
  std::string skip_reason;  // "no valid pixel", "non-finite loss" or "non-finite gradient"; empty when not skipped
  double seconds = 0;
};

struct TrainingBatch {
  torch::Tensor left, right, disparity, valid;  // B x 3 x H x W (0..255), B x 1 x H x W
  std::vector<int64_t> unlabelled;              // rows without ground truth (self-supervised)
};

class Trainer {
 public:
  // model (and teacher): moved to options.device. A teacher is required exactly when options.teacher names one.
  // Throws std::invalid_argument on bad options.
  Trainer(MlgStereo model, TrainerOptions options, std::shared_ptr<const SampleSource> data,
          MlgStereo teacher = MlgStereo{nullptr});
  ~Trainer();

  StepStats step();
  int64_t next_step() const { return next_step_; }
  bool finished() const { return next_step_ >= options_.total_steps; }
  const TrainerOptions& options() const { return options_; }
  MlgStereo& model() { return model_; }
  int64_t trainable_parameter_count() const;

  // The batch of step s (CPU), deterministic.
  TrainingBatch batch(int64_t step) const;

  // Weights, buffers, optimizer moments, step, options and model configuration in one safetensors file.
  void save_checkpoint(const std::string& path) const;
  // Restores a checkpoint of the same configuration; errors start with the path.
  void load_checkpoint(const std::string& path);

 private:
  TrainingBatch take_batch(int64_t step);
  // Forward, backward, clipping and the optimizer step on one batch; fills stats (skipped: no update).
  void update(const TrainingBatch& b, StepStats& stats);
  // The supervised and self-supervised losses of one batch, summed (differentiable); fills stats.
  torch::Tensor batch_loss(const TrainingBatch& b, StepStats& stats);
  // RunSettings::initial_disparity for this step (TrainerOptions::warm_start), `rows` rows; undefined: d0.
  torch::Tensor warm_start_for(const TrainingBatch& b, int64_t rows) const;
  // The teacher's sequence loss on the batch's pairs as given (left, right: B x 3 x H x W on the device, the
  // rows the forward pass already has there; not the mirrored ones); fills stats.
  torch::Tensor teacher_loss(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& initial,
                             const std::vector<torch::Tensor>& iterations, StepStats& stats);

  MlgStereo model_;
  MlgStereo teacher_{nullptr};
  TrainerOptions options_;
  std::shared_ptr<const SampleSource> data_;
  std::unique_ptr<AdamW> optimizer_;
  OneCycleSchedule schedule_;
  torch::Device device_;
  int64_t next_step_ = 0;
  int64_t prefetched_step_ = -1;
  std::future<TrainingBatch> prefetch_;
};

struct CheckpointInfo {
  std::string config_json;   // model_config_to_json
  std::string options_json;  // trainer_options_to_json
  int64_t step = 0;          // the next step to run
};
// Reads the metadata only (to build the model and data before load_checkpoint). Errors start with the path.
CheckpointInfo read_checkpoint_info(const std::string& path);

constexpr const char* kCheckpointFormat = "mlg_stereo_checkpoint";

}  // namespace mlg_stereo
