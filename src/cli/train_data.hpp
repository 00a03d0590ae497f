// Where `mlg_stereo train` takes its pairs from: generated scenes (with photo textures), dataset folders and
// unlabelled real pairs, mixed in turn; and the folders as a run records them.
#pragma once

#include <memory>
#include <string>

#include "mlg_stereo/training/sample_source.hpp"
#include "mlg_stereo/training/trainer.hpp"

namespace mlg_stereo::train_cli {

// The sample source of the options' data (dataset folders, textures and unlabelled pairs need OpenCV; without
// it they throw saying so).
std::shared_ptr<const SampleSource> make_data(const TrainerOptions& o);

// A folder as a run records it: a relative path is kept as given, an absolute one becomes relative to the
// working folder (the repository root in docs/training.md's commands), so that checkpoints, model files and
// summaries name no folder of the machine that trained them and a run resumes from the same working folder.
std::string portable_path(const std::string& path);
// portable_path on the texture folders and on the ROOT of every --dataset KIND:ROOT and --unlabelled
// KIND:ROOT[@A..B] of a new run's options.
void make_paths_portable(TrainerOptions& o);

}  // namespace mlg_stereo::train_cli
