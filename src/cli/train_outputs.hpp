// What a `mlg_stereo train` run writes into its --output folder: the checkpoint and the exported model file,
// the CSV log (one row a step, cut back to the checkpoint's step when a run resumes) and the summary.
#pragma once

#include <cstdint>
#include <fstream>
#include <string>

#include "mlg_stereo/training/trainer.hpp"

namespace mlg_stereo::train_cli {

std::string checkpoint_path(const std::string& output);
std::string model_path(const std::string& output);
std::string log_path(const std::string& output);

// The checkpoint (to resume from) and the model file (to run), with the trained steps, the trained range
// (the generated scenes') and the training options in its metadata.
void save_run(Trainer& trainer, const std::string& output);

// train_log.csv: keeps the rows of the steps before `next_step` (a resumed run rewrites the steps after its
// checkpoint) and appends one row a step, flushed.
class TrainLog {
 public:
  TrainLog(const std::string& output, int64_t next_step);
  void append(const StepStats& s);

 private:
  std::ofstream out_;
};

// This invocation's totals for summary.json.
struct RunTotals {
  int64_t steps = 0;
  double seconds = 0, loss_sum = 0, epe_sum = 0;
  int64_t recent = 0;  // steps averaged into loss_sum and epe_sum
  int64_t skipped = 0;            // steps without an update
  int64_t consecutive_skipped = 0;  // at the end of the run
  std::string stopped_because;    // empty, or why the run ended early with an error
};
// summary.json: where the run stands, this invocation's totals, the machine's threads and the data (as
// SampleSource::describe says it, with the folders as the options record them).
void write_summary(const std::string& output, const Trainer& t, const RunTotals& r, const std::string& data);

}  // namespace mlg_stereo::train_cli
