// One .safetensors file is one runnable model: the weights plus the configuration in the metadata.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "mlg_stereo/network/full_resolution_refinement.hpp"
#include "mlg_stereo/network/mlg_stereo_model.hpp"

namespace mlg_stereo {

// Metadata keys written into every model file.
constexpr const char* kMetaFormat = "format";              // "mlg_stereo"
constexpr const char* kMetaFormatVersion = "format_version";  // "1"
constexpr const char* kMetaConfig = "config";              // model_config_to_json()
// Largest disparity (px at the network's input) of the training scenes: what input_scale "auto" fits the
// requested range into. Absent in files written before it existed.
constexpr const char* kMetaTrainedMaxDisparity = "trained_max_disparity";
// refinement_options_to_json() of the learned full-resolution refinement the file carries (its tensors under
// kRefinementPrefix, trained on this network's output); absent when it has none.
constexpr const char* kMetaRefinement = "full_resolution_refinement";
constexpr const char* kRefinementPrefix = "full_resolution_refinement.";

// A model with random weights (seeded, so runs are reproducible).
MlgStereo create_model(const ModelConfig& config, uint64_t seed = 0);

// Writes weights and buffers (BatchNorm statistics included) of `model`, and its configuration; with a
// `refinement`, its weights and options too.
void save_model(const std::string& path, MlgStereo& model, const std::map<std::string, std::string>& metadata = {},
                FullResolutionRefinement refinement = nullptr);

struct LoadedModel {
  MlgStereo model{nullptr};
  FullResolutionRefinement refinement{nullptr};  // null when the file has none
  std::map<std::string, std::string> metadata;
};

// Strict: a missing, unexpected or wrongly shaped tensor is an error listing them by name (the network's
// and, where the metadata announces one, the refinement's). Errors start with the path.
LoadedModel load_model(const std::string& path);

// The network (and the refinement, when not null) on `device` for inference at `precision`: weights in the
// storage type (common/cpu_autocast.hpp), eval mode, 2-D convolutions channels-last on the CPU (oneDNN without
// reorders); the refinement's convolutions bf16 where the feature network runs bf16. What the mlg backend and
// bench's network-only cases do alike.
void prepare_for_inference(MlgStereo& model, FullResolutionRefinement refinement, const torch::Device& device,
                           torch::ScalarType precision);

// Puts a DINOv2 backbone (official torch.save or Hugging Face layout) into the model's ViT, checking that
// its size matches the configuration. Position embeddings keep their 37x37 table and are interpolated at
// run time (cached per grid).
void import_dinov2_backbone(MlgStereo& model, const std::string& checkpoint_path);

// Parameter count per paper module (backbone, fusion, heads, stem+spx, LCV, GCV, LGRU) and in total.
std::map<std::string, int64_t> parameter_breakdown(MlgStereo& model);

}  // namespace mlg_stereo
