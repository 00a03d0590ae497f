// AdamW (decoupled weight decay, Loshchilov & Hutter; the update of torch.optim.AdamW) over named
// parameters. Our own rather than torch::optim::AdamW because its state is keyed by tensor address: here it
// is keyed by parameter name, so a checkpoint stores it as plain named tensors and resumes exactly.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/weights/tensor_map.hpp"

namespace mlg_stereo {

struct AdamWOptions {
  double beta1 = 0.9, beta2 = 0.999;
  double epsilon = 1e-8;
  double weight_decay = 1e-5;
};

class AdamW {
 public:
  // The parameters it updates, by name (the trainable ones: requires_grad).
  AdamW(std::vector<std::pair<std::string, torch::Tensor>> parameters, AdamWOptions options);

  // One update at learning rate lr from the gradients now held; a parameter without a gradient is skipped.
  void step(double lr);
  void zero_grad();

  int64_t steps_taken() const { return step_; }
  // "exp_avg.NAME", "exp_avg_sq.NAME" for every parameter; the step count goes into the checkpoint metadata.
  TensorMap state() const;
  // Throws std::runtime_error naming a missing or misshapen entry.
  void load_state(const TensorMap& state, int64_t steps_taken);

 private:
  struct Slot {
    std::string name;
    torch::Tensor param, exp_avg, exp_avg_sq;
  };
  std::vector<Slot> slots_;
  AdamWOptions options_;
  int64_t step_ = 0;
};

}  // namespace mlg_stereo
