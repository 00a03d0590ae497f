// `mlg_stereo train`'s command line: its options and help, the trainer's options and the run's control taken
// from them, and the options that a resumed run takes from its checkpoint instead.
#pragma once

#include <cstdint>
#include <string>

#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/training/trainer.hpp"

namespace mlg_stereo::train_cli {

const cli::ArgParser& parser();
std::string usage();

// How this invocation runs; not part of the training, so free to change when resuming.
struct RunControl {
  std::string output;
  int64_t stop_after = -1;
  double max_minutes = -1;
  int64_t checkpoint_every = 100, log_every = 10;
  int threads = 0;
  int64_t max_skipped = 20;  // consecutive skipped steps that end the run with an error
};
RunControl control_from_args(const cli::ParsedArgs& a);

// A new run's options. Throws cli::UsageError or cli::ValueError naming the option.
TrainerOptions options_from_args(const cli::ParsedArgs& a);
// --steps, the schedule length (a resumed run may change it).
int64_t schedule_steps(const cli::ParsedArgs& a);
// Throws cli::UsageError naming an option that the checkpoint fixes when resuming.
void reject_options_fixed_on_resume(const cli::ParsedArgs& a);

}  // namespace mlg_stereo::train_cli
