#include "mlg_stereo/training/adamw.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mlg_stereo {

AdamW::AdamW(std::vector<std::pair<std::string, torch::Tensor>> parameters, AdamWOptions options)
    : options_(options) {
  for (auto& [name, p] : parameters) {
    // Moments in fp32 whatever the parameter dtype, so bf16 weights still accumulate small updates.
    auto zeros = torch::zeros_like(p, p.options().dtype(torch::kFloat));
    slots_.push_back({name, p, zeros, zeros.clone()});
  }
}

void AdamW::zero_grad() {
  for (auto& s : slots_) {
    if (s.param.mutable_grad().defined()) s.param.mutable_grad() = torch::Tensor();
  }
}

void AdamW::step(double lr) {
  torch::NoGradGuard no_grad;
  ++step_;
  const double bias1 = 1.0 - std::pow(options_.beta1, static_cast<double>(step_));
  const double bias2 = 1.0 - std::pow(options_.beta2, static_cast<double>(step_));
  for (auto& s : slots_) {
    const auto& grad = s.param.grad();
    if (!grad.defined()) continue;
    const auto g = grad.to(torch::kFloat);
    s.param.mul_(1.0 - lr * options_.weight_decay);
    s.exp_avg.mul_(options_.beta1).add_(g, 1.0 - options_.beta1);
    s.exp_avg_sq.mul_(options_.beta2).addcmul_(g, g, 1.0 - options_.beta2);
    const auto denom = (s.exp_avg_sq.sqrt() / std::sqrt(bias2)).add_(options_.epsilon);
    s.param.add_((s.exp_avg / denom).to(s.param.scalar_type()), -lr / bias1);
  }
}

TensorMap AdamW::state() const {
  TensorMap out;
  for (const auto& s : slots_) {
    out["exp_avg." + s.name] = s.exp_avg;
    out["exp_avg_sq." + s.name] = s.exp_avg_sq;
  }
  return out;
}

void AdamW::load_state(const TensorMap& state, int64_t steps_taken) {
  std::ostringstream problems;
  for (const auto& s : slots_) {
    for (const char* kind : {"exp_avg.", "exp_avg_sq."}) {
      const auto it = state.find(kind + s.name);
      if (it == state.end()) {
        problems << " missing " << kind << s.name << ";";
      } else if (it->second.sizes() != s.param.sizes()) {
        problems << " " << kind << s.name << " has shape " << it->second.sizes() << ", expected " << s.param.sizes()
                 << ";";
      }
    }
  }
  if (!problems.str().empty()) throw std::runtime_error("optimizer state does not match the model:" + problems.str());
  torch::NoGradGuard no_grad;
  for (auto& s : slots_) {
    s.exp_avg.copy_(state.at("exp_avg." + s.name));
    s.exp_avg_sq.copy_(state.at("exp_avg_sq." + s.name));
  }
  step_ = steps_taken;
}

}  // namespace mlg_stereo
