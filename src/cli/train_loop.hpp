// The run loop of `mlg_stereo train`: steps until the schedule, --stop-after or --max-minutes ends the run or
// SIGINT/SIGTERM asks it to stop, with a progress line, a log row a step and a checkpoint every
// --checkpoint-every steps and at the end, then the summary.
#pragma once

#include <string>

#include "mlg_stereo/training/trainer.hpp"
#include "train_options.hpp"

namespace mlg_stereo::train_cli {

// `data`: the sample source's description, for the summary. Returns the exit code: 0, or 130 when interrupted.
int train(Trainer& trainer, const RunControl& c, const std::string& data);

}  // namespace mlg_stereo::train_cli
