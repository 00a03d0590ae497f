#include "mlg_stereo/training/trainer.hpp"

#include <ATen/Parallel.h>
#include <ATen/autocast_mode.h>
#include <torch/version.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/trainable_parameters.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "mlg_stereo/weights/state_dict.hpp"
#include "scene_random.hpp"

namespace mlg_stereo {
namespace {

// bf16 autocast on CUDA for the forward pass; the API moved in libtorch 2.4.
class AutocastGuard {
 public:
  explicit AutocastGuard(bool enable) : on_(enable) { set(on_); }
  ~AutocastGuard() {
    if (!on_) return;
    set(false);
    at::autocast::clear_cache();
  }
  AutocastGuard(const AutocastGuard&) = delete;
  AutocastGuard& operator=(const AutocastGuard&) = delete;

 private:
  static void set(bool enabled) {
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
    at::autocast::set_autocast_dtype(at::kCUDA, at::kBFloat16);
    at::autocast::set_autocast_enabled(at::kCUDA, enabled);
#else
    at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
    at::autocast::set_enabled(enabled);
#endif
  }
  bool on_;
};

torch::Device training_device(const std::string& name) {
  const torch::Device device(name);  // throws c10::Error naming a malformed device string
  if (device.is_cuda() && !torch::cuda::is_available()) {
    throw std::invalid_argument("training device '" + name + "': CUDA is not available in this build or machine");
  }
  return device;
}

void validate(const TrainerOptions& o) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("training options: " + what);
  };
  require(o.total_steps >= 1, "total_steps must be >= 1");
  require(o.batch_size >= 1, "batch_size must be >= 1");
  require(o.train_iterations >= 1 && o.train_iterations <= 64, "train_iterations must be in 1..64");
  require(o.learning_rate > 0 && o.clip_norm > 0, "learning_rate and clip_norm must be > 0");
  require(o.precision == "fp32" || o.precision == "bf16", "precision must be fp32 or bf16, got " + o.precision);
  require(o.augmentation.crop_height >= 64 && o.augmentation.crop_width >= 64, "crop must be at least 64x64");
  validate_run_settings(RunSettings{o.train_iterations, o.max_disparity, true});
}

}  // namespace

Trainer::Trainer(MlgStereo model, TrainerOptions options, std::shared_ptr<const SampleSource> data)
    : model_(std::move(model)), options_(std::move(options)), data_(std::move(data)),
      device_(training_device(options_.device)) {
  validate(options_);
  if (!data_) throw std::invalid_argument("Trainer: no sample source");
  if (options_.precision == "bf16" && !device_.is_cuda()) {
    throw std::invalid_argument("training options: bf16 autocast needs a CUDA device");
  }
  model_->to(device_);
  optimizer_ = std::make_unique<AdamW>(set_trainable_parameters(model_, options_.trainable_backbone_blocks),
                                       options_.adamw);
  schedule_.max_lr = options_.learning_rate;
  schedule_.total_steps = options_.total_steps + 100;
}

Trainer::~Trainer() {
  if (prefetch_.valid()) prefetch_.wait();
}

int64_t Trainer::trainable_parameter_count() const {
  int64_t n = 0;
  for (const auto& p : model_->parameters()) n += p.requires_grad() ? p.numel() : 0;
  return n;
}

TrainingBatch Trainer::batch(int64_t step) const {
  std::vector<torch::Tensor> l, r, d, v;
  for (int64_t j = 0; j < options_.batch_size; ++j) {
    const auto index = static_cast<uint64_t>(step * options_.batch_size + j);
    const auto sample = data_->sample(index);
    const auto a = augment_sample(sample, options_.augmentation, training_detail::mix64(options_.seed + index));
    l.push_back(a.left);
    r.push_back(a.right);
    d.push_back(a.disparity);
    v.push_back(a.valid);
  }
  return {torch::stack(l), torch::stack(r), torch::stack(d), torch::stack(v)};
}

TrainingBatch Trainer::take_batch(int64_t step) {
  if (prefetched_step_ == step && prefetch_.valid()) {
    prefetched_step_ = -1;
    return prefetch_.get();
  }
  return batch(step);
}

StepStats Trainer::step() {
  const auto start = std::chrono::steady_clock::now();
  StepStats stats;
  stats.step = next_step_;
  auto b = take_batch(next_step_);
  if (next_step_ + 1 < options_.total_steps) {
    // The next batch is made on one core while this step computes (generation is many small ops).
    prefetched_step_ = next_step_ + 1;
    prefetch_ = std::async(std::launch::async, [this, s = prefetched_step_] {
      at::set_num_threads(1);
      return batch(s);
    });
  }
  model_->train();
  if (options_.freeze_batchnorm) freeze_batchnorm(*model_);
  optimizer_->zero_grad();

  const auto gt = b.disparity.to(device_), valid = b.valid.to(device_);
  SequenceLoss loss;
  {
    AutocastGuard autocast(options_.precision == "bf16");
    auto out = model_->forward(b.left.to(device_), b.right.to(device_),
                               RunSettings{options_.train_iterations, options_.max_disparity, true});
    loss = sequence_loss(out.initial, out.iterations, gt, valid, options_.loss);
  }
  stats.valid_pixels = loss.valid_pixels;
  stats.loss = loss.total.item<double>();
  stats.loss_initial = loss.initial.item<double>();
  stats.loss_iterative = loss.iterative.item<double>();
  stats.epe = loss.epe.item<double>();
  stats.learning_rate = schedule_.learning_rate(next_step_);
  stats.skipped = loss.valid_pixels == 0 || !std::isfinite(stats.loss);
  if (!stats.skipped) {
    loss.total.backward();
    std::vector<torch::Tensor> params;
    for (const auto& p : model_->parameters()) {
      if (p.requires_grad()) params.push_back(p);
    }
    stats.grad_norm = torch::nn::utils::clip_grad_norm_(params, options_.clip_norm);
    stats.skipped = !std::isfinite(stats.grad_norm);
    if (!stats.skipped) optimizer_->step(stats.learning_rate);
  }
  optimizer_->zero_grad();
  ++next_step_;
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

void Trainer::save_checkpoint(const std::string& path) const {
  TensorMap tensors;
  for (const auto& [name, t] : state_dict(*model_)) tensors["model." + name] = t;
  for (const auto& [name, t] : optimizer_->state()) tensors["optimizer." + name] = t;
  save_safetensors(path, tensors,
                   {{"format", kCheckpointFormat},
                    {"step", std::to_string(next_step_)},
                    {"optimizer_steps", std::to_string(optimizer_->steps_taken())},
                    {"config", model_config_to_json(model_->config())},
                    {"trainer_options", trainer_options_to_json(options_)}});
}

void Trainer::load_checkpoint(const std::string& path) {
  const auto file = load_safetensors(path);
  const auto info = read_checkpoint_info(path);
  // Compared after parsing, so a file written before a field existed (it takes its default) still resumes.
  if (model_config_to_json(model_config_from_json(info.config_json, path)) != model_config_to_json(model_->config())) {
    throw std::runtime_error(path + ": the checkpoint's model configuration differs from the model being trained");
  }
  load_state_dict_strict(*model_, select_prefix(file.tensors, "model."), path);
  const auto& meta = file.metadata;
  const auto it = meta.find("optimizer_steps");
  optimizer_->load_state(select_prefix(file.tensors, "optimizer."), it == meta.end() ? 0 : std::stoll(it->second));
  next_step_ = info.step;
  prefetched_step_ = -1;
}

CheckpointInfo read_checkpoint_info(const std::string& path) {
  const auto file = load_safetensors(path);
  const auto& m = file.metadata;
  auto get = [&](const char* key) {
    const auto it = m.find(key);
    if (it == m.end()) throw std::runtime_error(path + ": not a training checkpoint (no '" + key + "' metadata)");
    return it->second;
  };
  if (get("format") != kCheckpointFormat) {
    throw std::runtime_error(path + ": not a training checkpoint (format '" + get("format") + "')");
  }
  CheckpointInfo info{get("config"), get("trainer_options"), 0};
  try {
    info.step = std::stoll(get("step"));
  } catch (const std::logic_error&) {
    throw std::runtime_error(path + ": bad 'step' metadata '" + get("step") + "'");
  }
  return info;
}

}  // namespace mlg_stereo
