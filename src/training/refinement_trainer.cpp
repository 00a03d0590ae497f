#include "mlg_stereo/training/refinement_trainer.hpp"

#include <algorithm>
#include <random>
#include <stdexcept>

#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "mlg_stereo/weights/state_dict.hpp"

namespace F = torch::nn::functional;

namespace mlg_stereo {
namespace {

constexpr const char* kFormat = "mlg_stereo_refinement_checkpoint";

struct Crop {
  int64_t y = 0, x = 0, h = 0, w = 0;
};

Crop random_crop(const torch::Tensor& image, int64_t side, std::mt19937_64& rng) {
  Crop c;
  c.h = std::min(side, image.size(2));
  c.w = std::min(side, image.size(3));
  c.y = std::uniform_int_distribution<int64_t>(0, image.size(2) - c.h)(rng);
  c.x = std::uniform_int_distribution<int64_t>(0, image.size(3) - c.w)(rng);
  return c;
}

torch::Tensor cut(const torch::Tensor& t, const Crop& c) {
  return t.slice(2, c.y, c.y + c.h).slice(3, c.x, c.x + c.w);
}

void check_sample(const RefinementSample& s, bool labelled) {
  const auto ok = [&](const torch::Tensor& t) {
    return t.defined() && t.dim() == 4 && t.size(0) == 1 && t.size(1) == 1 && t.sizes().equals(s.left.sizes());
  };
  if (!ok(s.left) || !ok(s.right) || !ok(s.estimate) || (labelled && !ok(s.truth)) ||
      (s.sgbm.defined() && !ok(s.sgbm))) {
    throw std::invalid_argument("refinement training pair '" + s.name + "': left, right, estimate" +
                                (labelled ? ", truth" : "") + (s.sgbm.defined() ? ", sgbm" : "") +
                                " must be 1 x 1 x H x W of one size");
  }
}

// Mean over the crop's pixels that land inside the right image of the 3x3 mean |left - right(x - d)|; d is
// the refined disparity of the crop, the right image the whole one (matches may leave the crop).
torch::Tensor photometric_term(const torch::Tensor& left_crop, const torch::Tensor& right, const torch::Tensor& d,
                               const Crop& c) {
  const auto h = right.size(2), w = right.size(3);
  const auto xs = torch::arange(c.x, c.x + c.w, d.options()).view({1, 1, 1, c.w}) - d;  // 1 x 1 x h x w
  const auto ys = torch::arange(c.y, c.y + c.h, d.options()).view({1, 1, c.h, 1}).expand_as(xs);
  const auto grid = torch::stack({2 * xs / std::max<int64_t>(w - 1, 1) - 1, 2 * ys / std::max<int64_t>(h - 1, 1) - 1},
                                 -1)[0];  // 1 x h x w x 2
  const auto warped = F::grid_sample(right, grid, F::GridSampleFuncOptions().mode(torch::kBilinear)
                                                      .padding_mode(torch::kBorder).align_corners(true));
  const auto inside = ((xs >= 0) & (xs <= static_cast<double>(w - 1))).to(d.scalar_type());
  const auto error = F::avg_pool2d((left_crop - warped).abs(), F::AvgPool2dFuncOptions(3).stride(1).padding(1));
  return (error * inside).sum() / inside.sum().clamp_min(1);
}

}  // namespace

std::string refinement_trainer_options_to_json(const RefinementTrainerOptions& o) {
  JsonValue j = JsonValue::object();
  j["network"] = parse_json(refinement_options_to_json(o.network));
  j["total_steps"] = o.total_steps;
  j["batch"] = o.batch;
  j["unlabelled_batch"] = o.unlabelled_batch;
  j["crop"] = o.crop;
  j["learning_rate"] = o.learning_rate;
  j["pct_start"] = o.pct_start;
  j["weight_decay"] = o.weight_decay;
  j["truncation_px"] = o.truncation_px;
  j["self_weight"] = o.self_weight;
  j["seed"] = static_cast<int64_t>(o.seed);
  return dump_json(j, 2);
}

RefinementTrainer::RefinementTrainer(RefinementTrainerOptions options, std::vector<RefinementSample> labelled,
                                     std::vector<RefinementSample> unlabelled)
    : options_(std::move(options)) {
  const auto& o = options_;
  if (o.total_steps < 1 || o.batch < 1 || o.unlabelled_batch < 0 || o.crop < 8 || !(o.learning_rate > 0) ||
      !(o.truncation_px > 0) || !(o.self_weight >= 0) || !(o.pct_start > 0 && o.pct_start < 1)) {
    throw std::invalid_argument("refinement training options out of range: " + refinement_trainer_options_to_json(o));
  }
  if (labelled.empty()) throw std::invalid_argument("refinement training: no pair with ground truth");
  for (const auto& s : labelled) labelled_.push_back(prepare(s, true));
  for (const auto& s : unlabelled) unlabelled_.push_back(prepare(s, false));
  torch::manual_seed(o.seed);
  network_ = FullResolutionRefinement(o.network);
  network_->train();
  std::vector<std::pair<std::string, torch::Tensor>> parameters;
  for (auto& item : network_->named_parameters()) parameters.emplace_back(item.key(), item.value());
  AdamWOptions adamw;
  adamw.weight_decay = o.weight_decay;
  optimizer_ = std::make_unique<AdamW>(parameters, adamw);
  schedule_.max_lr = o.learning_rate;
  schedule_.total_steps = o.total_steps;
  schedule_.pct_start = o.pct_start;
}

RefinementTrainer::Prepared RefinementTrainer::prepare(const RefinementSample& s, bool labelled) const {
  check_sample(s, labelled);
  torch::NoGradGuard no_grad;
  Prepared p;
  p.features = refinement_input_features(options_.network, s.left, s.right, s.estimate, s.sgbm);  // 1 x C x H x W
  p.estimate = s.estimate;
  p.left = s.left;
  p.right = s.right;
  if (labelled) p.truth = s.truth;
  return p;
}

RefinementStepReport RefinementTrainer::step() {
  const auto& o = options_;
  std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(next_step_) + 1);
  const auto pick = [&](size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng); };
  RefinementStepReport report;
  report.step = next_step_;
  torch::Tensor supervised = torch::zeros({}), input_error = torch::zeros({});
  for (int64_t i = 0; i < o.batch; ++i) {
    const auto& p = labelled_[pick(labelled_.size())];
    const auto c = random_crop(p.features, o.crop, rng);
    const auto truth = cut(p.truth, c), estimate = cut(p.estimate, c);
    const auto refined = estimate + network_->residual(cut(p.features, c));  // 1 x 1 x h x w
    const auto valid = (truth > 0).to(torch::kFloat32);
    const auto count = valid.sum().clamp_min(1);
    supervised = supervised + ((refined - truth).abs().clamp_max(o.truncation_px) * valid).sum() / count;
    input_error = input_error + ((estimate - truth).abs().clamp_max(o.truncation_px) * valid).sum() / count;
  }
  supervised = supervised / static_cast<double>(o.batch);
  auto loss = supervised;
  torch::Tensor photometric = torch::zeros({});
  if (!unlabelled_.empty() && o.unlabelled_batch > 0 && o.self_weight > 0) {
    for (int64_t i = 0; i < o.unlabelled_batch; ++i) {
      const auto& p = unlabelled_[pick(unlabelled_.size())];
      const auto c = random_crop(p.features, o.crop, rng);
      const auto refined = cut(p.estimate, c) + network_->residual(cut(p.features, c));
      photometric = photometric + photometric_term(cut(p.left, c), p.right, refined, c);
    }
    photometric = photometric / static_cast<double>(o.unlabelled_batch);
    loss = loss + o.self_weight * photometric;
  }
  report.learning_rate = schedule_.learning_rate(next_step_);
  optimizer_->zero_grad();
  loss.backward();
  optimizer_->step(report.learning_rate);
  report.loss = loss.item<double>();
  report.supervised = supervised.item<double>();
  report.input_error = input_error.item<double>() / static_cast<double>(o.batch);
  report.photometric = photometric.item<double>();
  ++next_step_;
  return report;
}

void RefinementTrainer::save_checkpoint(const std::string& path) const {
  TensorMap tensors;
  for (const auto& [name, t] : state_dict(*network_)) tensors["network." + name] = t.detach().contiguous();
  for (const auto& [name, t] : optimizer_->state()) tensors["optimizer." + name] = t;
  save_safetensors(path, tensors,
                   {{"format", kFormat},
                    {"step", std::to_string(next_step_)},
                    {"optimizer_steps", std::to_string(optimizer_->steps_taken())},
                    {"trainer_options", refinement_trainer_options_to_json(options_)}});
}

void RefinementTrainer::load_checkpoint(const std::string& path) {
  const auto file = load_safetensors(path);
  const auto get = [&](const char* key) {
    const auto it = file.metadata.find(key);
    if (it == file.metadata.end()) {
      throw std::runtime_error(path + ": not a refinement training checkpoint (no '" + key + "' metadata)");
    }
    return it->second;
  };
  if (get("format") != kFormat) throw std::runtime_error(path + ": not a refinement training checkpoint");
  if (get("trainer_options") != refinement_trainer_options_to_json(options_)) {
    throw std::runtime_error(path + ": written under other training options: " + get("trainer_options"));
  }
  try {
    torch::NoGradGuard no_grad;
    load_state_dict_strict(*network_, select_prefix(file.tensors, "network."), path);
    optimizer_->load_state(select_prefix(file.tensors, "optimizer."), std::stoll(get("optimizer_steps")));
    next_step_ = std::stoll(get("step"));
  } catch (const std::logic_error&) {
    throw std::runtime_error(path + ": bad 'step' or 'optimizer_steps' metadata");
  }
}

}  // namespace mlg_stereo
