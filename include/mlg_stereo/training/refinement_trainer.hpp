// Training of the learned full-resolution refinement (network/full_resolution_refinement.hpp) on a fixed
// network's outputs: the network is not trained, so each pair's estimate is computed once (by the caller) and
// the refinement learns the residual to the ground truth on random crops. A truncated L1 on pairs with ground
// truth, plus, on real pairs without (the unlabelled frames a shipped model may train on), a photometric term:
// the 3x3 mean of |left - right(x - refined d)|. libtorch only: no OpenCV, no ROS.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "mlg_stereo/network/full_resolution_refinement.hpp"
#include "mlg_stereo/training/adamw.hpp"
#include "mlg_stereo/training/one_cycle_schedule.hpp"

namespace mlg_stereo {

struct RefinementSample {
  std::string name;
  torch::Tensor left, right;  // 1 x 1 x H x W grey in [0, 1]
  torch::Tensor estimate;     // 1 x 1 x H x W px, finite: what the refinement starts from
  torch::Tensor truth;        // 1 x 1 x H x W px, 0 where unknown; undefined for a pair without ground truth
  torch::Tensor sgbm;         // 1 x 1 x H x W px, NaN = no answer: the fusion's SGBM (read with sgbm_input)
};

struct RefinementTrainerOptions {
  FullResolutionRefinementOptions network;
  int64_t total_steps = 1500;
  int64_t batch = 8;             // crops with ground truth per step
  int64_t unlabelled_batch = 2;  // crops of pairs without, per step (when there are any)
  int64_t crop = 128;            // px, square (smaller images: their size)
  double learning_rate = 1e-3;   // peak of the one-cycle schedule
  double pct_start = 0.1;
  double weight_decay = 1e-5;
  double truncation_px = 6;      // of the L1: a wrong estimate far off is not the refinement's to fix
  double self_weight = 20;       // of the photometric term (grey levels / 255) against the L1 (px)
  uint64_t seed = 0;
};

std::string refinement_trainer_options_to_json(const RefinementTrainerOptions& options);

struct RefinementStepReport {
  int64_t step = 0;
  double loss = 0;           // the total minimised
  double supervised = 0;     // truncated L1 of the refined crops, px
  double input_error = 0;    // the same of the estimate the crops started from
  double photometric = 0;    // mean of the photometric term (0 without unlabelled pairs)
  double learning_rate = 0;
};

class RefinementTrainer {
 public:
  // Throws std::invalid_argument when no labelled pair is given, a pair's tensors disagree in shape, or an
  // option is out of range (naming it).
  RefinementTrainer(RefinementTrainerOptions options, std::vector<RefinementSample> labelled,
                    std::vector<RefinementSample> unlabelled = {});

  // One step; the crops are a function of (seed, step) alone, so a resumed run sees what an uninterrupted
  // one would.
  RefinementStepReport step();
  int64_t steps_taken() const { return next_step_; }
  bool finished() const { return next_step_ >= options_.total_steps; }

  // The refinement's weights, the optimiser's state and the step; load_checkpoint refuses a file written
  // under other options.
  void save_checkpoint(const std::string& path) const;
  void load_checkpoint(const std::string& path);

  FullResolutionRefinement network() const { return network_; }
  const RefinementTrainerOptions& options() const { return options_; }

 private:
  struct Prepared {
    torch::Tensor features, estimate, truth, left, right;  // 1 x C x H x W and 1 x 1 x H x W
  };
  Prepared prepare(const RefinementSample& sample, bool labelled) const;

  RefinementTrainerOptions options_;
  std::vector<Prepared> labelled_, unlabelled_;
  FullResolutionRefinement network_{nullptr};
  std::unique_ptr<AdamW> optimizer_;
  OneCycleSchedule schedule_;
  int64_t next_step_ = 0;
};

}  // namespace mlg_stereo
