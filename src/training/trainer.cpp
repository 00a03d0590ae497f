#include "mlg_stereo/training/trainer.hpp"
#include "mlg_stereo/training/warm_start_augmentation.hpp"

#include <ATen/Parallel.h>
#include <ATen/autocast_mode.h>
#include <torch/version.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <cmath>
#include <stdexcept>

#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/network/ops/operator_check.hpp"
#include "mlg_stereo/training/distillation.hpp"
#include "mlg_stereo/training/trainable_parameters.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "mlg_stereo/common/cpu_autocast.hpp"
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
  static void set(bool enabled) { set_bf16_autocast(torch::kCUDA, enabled); }
  bool on_;
};

bool detect_anomaly() {
  static const bool on = [] {
    const char* v = std::getenv("MLG_STEREO_DETECT_ANOMALY");
    return v != nullptr && std::string(v) == "1";
  }();
  return on;
}

void validate(const TrainerOptions& o) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("training options: " + what);
  };
  require(o.total_steps >= 1, "total_steps must be >= 1");
  require(o.batch_size >= 1, "batch_size must be >= 1");
  require(o.train_iterations >= ranges::kMinIterations && o.train_iterations <= ranges::kMaxIterations,
          "train_iterations must be in " + std::to_string(ranges::kMinIterations) + ".." +
              std::to_string(ranges::kMaxIterations));
  require(o.learning_rate > 0 && o.clip_norm > 0, "learning_rate and clip_norm must be > 0");
  require(o.precision == "fp32" || o.precision == "bf16", "precision must be fp32 or bf16, got " + o.precision);
  require(o.augmentation.crop_height >= 64 && o.augmentation.crop_width >= 64, "crop must be at least 64x64");
  require(o.self_supervised.weight >= 0 && o.self_supervised.smoothness >= 0 && o.self_supervised.left_right >= 0,
          "self-supervised weights must be >= 0");
  validate_run_settings(RunSettings{o.train_iterations, o.max_disparity, true});
  require(o.teacher_iterations >= ranges::kMinIterations && o.teacher_iterations <= ranges::kMaxIterations,
          "teacher_iterations must be in " + std::to_string(ranges::kMinIterations) + ".." +
              std::to_string(ranges::kMaxIterations));
  require(o.teacher_weight >= 0, "teacher_weight must be >= 0");
}

}  // namespace

Trainer::Trainer(MlgStereo model, TrainerOptions options, std::shared_ptr<const SampleSource> data,
                 MlgStereo teacher)
    : model_(std::move(model)), teacher_(std::move(teacher)), options_(std::move(options)), data_(std::move(data)),
      device_(parse_device(options_.device)) {
  validate(options_);
  if (options_.teacher.empty() != teacher_.is_empty()) {
    throw std::invalid_argument(options_.teacher.empty() ? "Trainer: a teacher model without options.teacher"
                                                         : "Trainer: options.teacher '" + options_.teacher +
                                                               "' names a teacher, but none was given");
  }
  if (!teacher_.is_empty()) {
    teacher_->to(device_);
    for (auto& p : teacher_->parameters()) p.set_requires_grad(false);
  }
  // As IGEV (max_disp 192 for both): ground truth beyond the network's range is left out of the loss, so a
  // wider network range also supervises the wider disparities it is meant for. Derived here, not set by callers.
  options_.loss.max_disparity = static_cast<double>(options_.max_disparity);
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
  std::vector<int64_t> unlabelled;
  const auto photometric = photometric_augmentation(options_.augmentation);
  for (int64_t j = 0; j < options_.batch_size; ++j) {
    const auto index = static_cast<uint64_t>(step * options_.batch_size + j);
    const auto sample = data_->sample(index);
    const auto& augmentation = sample.labelled ? options_.augmentation : photometric;
    const auto a = augment_sample(sample, augmentation, training_detail::mix64(options_.seed + index));
    if (!a.labelled) unlabelled.push_back(j);
    l.push_back(a.left);
    r.push_back(a.right);
    d.push_back(a.disparity);
    v.push_back(a.labelled ? a.valid : torch::zeros_like(a.valid));
  }
  return {torch::stack(l), torch::stack(r), torch::stack(d), torch::stack(v), unlabelled};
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
  stats.learning_rate = schedule_.learning_rate(next_step_);
  update(b, stats);
  ++next_step_;
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

void Trainer::update(const TrainingBatch& b, StepStats& stats) {
  // Where libtorch's oneDNN computes convolution gradients wrongly on this CPU (operator_check.hpp), forward
  // and backward run without it: the backward of a convolution follows the kernel its forward chose.
  WithoutOneDnn native(device_.is_cpu() && !operator_routes().onednn_in_training);
  // MLG_STEREO_DETECT_ANOMALY=1: autograd names the first operator whose backward gives NaN (slow; to debug).
  std::optional<torch::autograd::DetectAnomalyGuard> anomaly;
  if (detect_anomaly()) anomaly.emplace();
  optimizer_->zero_grad();
  auto loss = batch_loss(b, stats);
  if (stats.valid_pixels == 0 && b.unlabelled.empty() && stats.loss_teacher == 0) {
    stats.skip_reason = "no valid pixel";
  }
  else if (!std::isfinite(stats.loss)) stats.skip_reason = "non-finite loss";
  if (stats.skip_reason.empty()) {
    loss.backward();
    std::vector<torch::Tensor> params;
    for (const auto& p : model_->parameters()) {
      if (p.requires_grad()) params.push_back(p);
    }
    stats.grad_norm = torch::nn::utils::clip_grad_norm_(params, options_.clip_norm);
    if (!std::isfinite(stats.grad_norm)) stats.skip_reason = "non-finite gradient";
    else optimizer_->step(stats.learning_rate);
  }
  stats.skipped = !stats.skip_reason.empty();
  optimizer_->zero_grad();
}

torch::Tensor Trainer::warm_start_for(const TrainingBatch& b, int64_t rows) const {
  const auto& o = options_.warm_start;
  if (o.probability <= 0) return {};
  // Drawn from the seed and the step, so that a resumed run draws what an uninterrupted one would.
  auto generator = at::detail::createCPUGenerator(options_.seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(next_step_));
  if (torch::rand({1}, generator).item<double>() >= o.probability) return {};
  auto initial = previous_frame_like(b.disparity, b.valid, o, generator);  // B x 1 x H x W, NaN unknown
  if (rows > initial.size(0)) {  // the mirrored unlabelled rows have no ground truth: d0 there
    initial = torch::cat({initial, torch::full({rows - initial.size(0), 1, initial.size(2), initial.size(3)}, NAN,
                                               initial.options())});
  }
  return initial.to(device_);
}

torch::Tensor Trainer::batch_loss(const TrainingBatch& b, StepStats& stats) {
  const auto batch = b.left.size(0);
  auto left = b.left.to(device_), right = b.right.to(device_);
  torch::Tensor rows;
  if (!b.unlabelled.empty()) {
    // The mirrored pair (flipped right as left) gives the right view's disparity, flipped back below.
    rows = torch::tensor(b.unlabelled, torch::kLong).to(device_);
    const auto mirrored_left = right.index_select(0, rows).flip({3}), mirrored_right = left.index_select(0, rows).flip({3});
    left = torch::cat({left, mirrored_left});    // [B + U, 3, H, W]
    right = torch::cat({right, mirrored_right});
  }
  RunSettings settings{options_.train_iterations, options_.max_disparity, true};
  settings.initial_disparity = warm_start_for(b, left.size(0));
  AutocastGuard autocast(options_.precision == "bf16");
  auto out = model_->forward(left, right, settings);
  auto first = [&](const torch::Tensor& t) { return t.narrow(0, 0, batch); };
  std::vector<torch::Tensor> iterations;
  for (const auto& d : out.iterations) iterations.push_back(first(d));
  const auto supervised = sequence_loss(first(out.initial), iterations, b.disparity.to(device_), b.valid.to(device_),
                                        options_.loss);
  stats.valid_pixels = supervised.valid_pixels;
  stats.loss_initial = supervised.initial.item<double>();
  stats.loss_iterative = supervised.iterative.item<double>();
  stats.epe = supervised.epe.item<double>();
  auto total = supervised.total;
  if (!teacher_.is_empty()) {
    total = total + teacher_loss(first(left), first(right), first(out.initial), iterations, stats);
  }
  if (!b.unlabelled.empty()) {
    std::vector<torch::Tensor> left_d, right_d;  // initial, then each iteration: [U, 1, H, W]
    const auto unlabelled = static_cast<int64_t>(b.unlabelled.size());
    auto split = [&](const torch::Tensor& d) {
      left_d.push_back(d.index_select(0, rows));
      right_d.push_back(d.narrow(0, batch, unlabelled).flip({3}));
    };
    split(out.initial);
    for (const auto& d : out.iterations) split(d);
    const auto self = self_supervised_loss(b.left.to(device_).index_select(0, rows), b.right.to(device_).index_select(0, rows),
                                           left_d, right_d, options_.self_supervised, options_.loss);
    stats.loss_self_supervised = self.total.item<double>();
    stats.photometric = self.photometric.item<double>();
    total = total + self.total;
  }
  stats.loss = total.item<double>();
  return total;
}

torch::Tensor Trainer::teacher_loss(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& initial,
                                    const std::vector<torch::Tensor>& iterations, StepStats& stats) {
  const auto target = teacher_target(teacher_, left, right, options_.teacher_iterations, options_.max_disparity);
  const auto loss = sequence_loss(initial, iterations, target.disparity, target.valid, options_.loss);
  stats.teacher_epe = loss.epe.item<double>();
  const auto weighted = options_.teacher_weight * loss.total;
  stats.loss_teacher = weighted.item<double>();
  return weighted;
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
