#include "mlg_stereo/model/model_file.hpp"

#include <stdexcept>

#include "mlg_stereo/common/cpu_autocast.hpp"
#include "mlg_stereo/network/ops/channels_last.hpp"
#include "mlg_stereo/weights/dinov2_import.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "mlg_stereo/weights/state_dict.hpp"

namespace mlg_stereo {
namespace {

constexpr const char* kBackbonePrefix = "feature_network.backbone.";

void clear_caches(MlgStereo& model) { model->feature_network->backbone->clear_cache(); }

}  // namespace

MlgStereo create_model(const ModelConfig& config, uint64_t seed) {
  torch::manual_seed(seed);
  MlgStereo model(config);
  model->eval();
  return model;
}

void save_model(const std::string& path, MlgStereo& model, const std::map<std::string, std::string>& metadata,
                FullResolutionRefinement refinement) {
  auto meta = metadata;
  meta[kMetaFormat] = "mlg_stereo";
  meta[kMetaFormatVersion] = "1";
  meta[kMetaConfig] = model_config_to_json(model->config());
  meta.erase(kMetaRefinement);
  TensorMap tensors;
  for (auto& [name, t] : state_dict(*model)) tensors[name] = t.detach().to(torch::kCPU).contiguous();
  if (refinement) {
    meta[kMetaRefinement] = refinement_options_to_json(refinement->options());
    for (auto& [name, t] : state_dict(*refinement)) {
      tensors[kRefinementPrefix + name] = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
    }
  }
  save_safetensors(path, tensors, meta);
}

LoadedModel load_model(const std::string& path) {
  auto file = load_safetensors(path);
  auto it = file.metadata.find(kMetaConfig);
  if (file.metadata[kMetaFormat] != "mlg_stereo" || it == file.metadata.end()) {
    throw std::runtime_error(path + ": not an mlg_stereo model file (no '" + std::string(kMetaConfig) +
                             "' in its metadata); a DINOv2 checkpoint is imported with --dinov2, not loaded");
  }
  LoadedModel loaded;
  loaded.metadata = file.metadata;
  loaded.model = MlgStereo(model_config_from_json(it->second, path + " metadata"));
  TensorMap network, refinement;
  for (auto& [name, t] : file.tensors) {
    if (name.rfind(kRefinementPrefix, 0) == 0) {
      refinement[name.substr(std::string(kRefinementPrefix).size())] = t;
    } else {
      network[name] = t;
    }
  }
  load_state_dict_strict(*loaded.model, network, path);
  const auto announced = file.metadata.find(kMetaRefinement);
  if (announced != file.metadata.end()) {
    loaded.refinement = FullResolutionRefinement(refinement_options_from_json(announced->second, path + " metadata"));
    load_state_dict_strict(*loaded.refinement, refinement, path + " (" + kRefinementPrefix + "*)");
    loaded.refinement->eval();
  } else if (!refinement.empty()) {
    throw std::runtime_error(path + ": has " + std::to_string(refinement.size()) + " tensors named " +
                             kRefinementPrefix + "* but no '" + kMetaRefinement + "' metadata to build them");
  }
  clear_caches(loaded.model);
  loaded.model->eval();
  return loaded;
}

void import_dinov2_backbone(MlgStereo& model, const std::string& checkpoint_path) {
  const auto official = load_dinov2_checkpoint(checkpoint_path);
  const auto info = inspect_dinov2(official, checkpoint_path);
  const auto& vit = model->config().vit;
  if (info.dim != vit.dim || info.depth != vit.depth || info.swiglu != vit.swiglu ||
      info.num_registers != vit.num_registers || info.pos_grid != vit.pos_grid) {
    throw std::runtime_error(checkpoint_path + ": DINOv2 with D=" + std::to_string(info.dim) + ", " +
                             std::to_string(info.depth) + " blocks, " + std::to_string(info.num_registers) +
                             " registers, grid " + std::to_string(info.pos_grid) + " does not fit configuration '" +
                             model->config().name + "' (D=" + std::to_string(vit.dim) + ", " +
                             std::to_string(vit.depth) + " blocks, " + std::to_string(vit.num_registers) +
                             " registers, grid " + std::to_string(vit.pos_grid) + ")");
  }
  load_state_dict_partial(*model, official, kBackbonePrefix, checkpoint_path);
  clear_caches(model);
}

std::map<std::string, int64_t> parameter_breakdown(MlgStereo& model) {
  // Longest matching prefix wins; the order mirrors architecture.md section 9.
  const std::vector<std::pair<std::string, std::string>> groups = {
      {"feature_network.backbone.", "backbone"},     {"feature_network.fusion.", "fusion"},
      {"feature_network.image_heads.", "heads"},     {"feature_network.context_heads.", "heads"},
      {"feature_network.stem.", "stem+spx"}, {"feature_network.quarter_stem.", "stem+spx"}, {"cost_volume.upsampler.", "stem+spx"},
      {"cost_volume.global_volume.", "GCV"},    {"cost_volume.", "LCV"},
      {"recurrent_unit.", "LGRU"},
  };
  std::map<std::string, int64_t> counts;
  for (const auto& item : model->named_parameters(/*recurse=*/true)) {
    std::string group = "other";
    size_t best = 0;
    for (const auto& [prefix, name] : groups) {
      if (item.key().rfind(prefix, 0) == 0 && prefix.size() > best) {
        group = name;
        best = prefix.size();
      }
    }
    counts[group] += item.value().numel();
    counts["total"] += item.value().numel();
  }
  return counts;
}

void prepare_for_inference(MlgStereo& model, FullResolutionRefinement refinement, const torch::Device& device,
                           torch::ScalarType precision) {
  model->to(device, storage_dtype(precision, device));
  model->eval();
  if (device.is_cpu()) convolutions_to_channels_last(*model);
  if (!refinement) return;
  // Features and residual fp32; the convolutions bf16 where the network's features are.
  refinement->to(device, uses_cpu_autocast(precision, device) ? torch::kBFloat16 : torch::kFloat32);
  refinement->eval();
  if (device.is_cpu()) convolutions_to_channels_last(*refinement);
}

}  // namespace mlg_stereo
