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

// A folder as a run records it, never as a walk out of the working folder: a relative path is kept as given;
// an absolute one inside the working folder (the repository root in docs/training.md's commands) becomes
// relative to it, one inside the home folder "~/..." (expand_home reads it back), any other stays as given.
// So checkpoints, model files and summaries name a folder that means the same on another machine.
std::string portable_path(const std::string& path);
// "~/X" -> $HOME/X; other paths unchanged.
std::string expand_home(const std::string& path);
// portable_path on the texture folders, the ROOT of every --dataset KIND:ROOT and --unlabelled
// KIND:ROOT[@A..B], and the teacher of a new run's options; with_home_expanded reads them back.
void make_paths_portable(TrainerOptions& o);
TrainerOptions with_home_expanded(TrainerOptions o);
// The source's description (the logs' and the summary's "data") with every folder named as `recorded` names it.
std::string describe_data(const SampleSource& source, const TrainerOptions& recorded);

}  // namespace mlg_stereo::train_cli
