#include "mlg_stereo/network/model_config.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/common/share_paths.hpp"

namespace mlg_stereo {
namespace {

void require(bool ok, const std::string& field, const std::string& why) {
  if (!ok) throw std::invalid_argument("model config: " + field + " " + why);
}

// Reads every field that is present; absent fields keep the defaults of ModelConfig (ViT-S sizes).
void read_vit(const JsonValue& j, VitConfig& v) {
  v.dim = j.int_or("dim", v.dim);
  v.depth = j.int_or("depth", v.depth);
  v.heads = j.int_or("heads", v.heads);
  v.ffn_hidden = j.int_or("ffn_hidden", v.ffn_hidden);
  v.swiglu = j.bool_or("swiglu", v.swiglu);
  v.num_registers = j.int_or("num_registers", v.num_registers);
  v.patch_size = j.int_or("patch_size", v.patch_size);
  v.pos_grid = j.int_or("pos_grid", v.pos_grid);
  v.middle_block = j.int_or("middle_block", v.middle_block);
  v.last_block = j.int_or("last_block", v.last_block);
  v.registers_antialias = j.bool_or("registers_antialias", v.registers_antialias);
  if (const auto* blocks = j.find("full_image_blocks")) {
    require(blocks->is_array() && blocks->size() == 4, "vit.full_image_blocks", "must list 4 block indices");
    for (size_t i = 0; i < 4; ++i) v.full_image_blocks[i] = blocks->at(i).as_int();
  }
}

JsonValue vit_to_json(const VitConfig& v) {
  JsonValue j = JsonValue::object();
  j["dim"] = v.dim;
  j["depth"] = v.depth;
  j["heads"] = v.heads;
  j["ffn_hidden"] = v.ffn_hidden;
  j["swiglu"] = v.swiglu;
  j["num_registers"] = v.num_registers;
  j["patch_size"] = v.patch_size;
  j["pos_grid"] = v.pos_grid;
  j["middle_block"] = v.middle_block;
  j["last_block"] = v.last_block;
  j["registers_antialias"] = v.registers_antialias;
  JsonValue blocks = JsonValue::array();
  for (auto b : v.full_image_blocks) blocks.push_back(b);
  j["full_image_blocks"] = blocks;
  return j;
}

// One table for reading and writing the integer fields, so the two can never disagree.
template <typename F>
void for_each_int_field(ModelConfig& c, F&& f) {
  f("window_tokens", c.window_tokens);
  f("full_window_stride", c.full_window_stride);
  f("half_window_stride", c.half_window_stride);
  f("fusion_dim", c.fusion_dim);
  f("feature_dim", c.feature_dim);
  f("hidden_dim", c.hidden_dim);
  f("full_image_max_tokens", c.full_image_max_tokens);
  f("stem4_channels", c.stem4_channels);
  f("groups", c.groups);
  f("latent_tokens", c.latent_tokens);
  f("latent_dim", c.latent_dim);
  f("embed_dim", c.embed_dim);
  f("patch_stride", c.patch_stride);
  f("attention_heads", c.attention_heads);
  f("mlp_ratio", c.mlp_ratio);
  f("num_bab", c.num_bab);
  f("lsa_window", c.lsa_window);
  f("gsa_ratio", c.gsa_ratio);
  f("context_dim", c.context_dim);
  f("query_dim", c.query_dim);
  f("radius", c.radius);
  f("levels", c.levels);
  f("motion_dim", c.motion_dim);
  f("motion_branch_dim", c.motion_branch_dim);
  f("head_dim", c.head_dim);
  f("trainable_last_blocks", c.trainable_last_blocks);
  f("max_disparity_train", c.max_disparity_train);
}

}  // namespace

void ModelConfig::validate() const {
  const auto& v = vit;
  require(v.dim > 0 && v.heads > 0 && v.dim % v.heads == 0, "vit.dim", "must be a positive multiple of vit.heads");
  require(v.depth > 0, "vit.depth", "must be positive");
  require(v.ffn_hidden > 0 && v.patch_size > 0 && v.pos_grid > 0, "vit", "sizes must be positive");
  auto block_ok = [&](int64_t b) { return b >= 0 && b < v.depth; };
  require(block_ok(v.middle_block) && block_ok(v.last_block), "vit.middle_block/last_block", "must be < vit.depth");
  for (auto b : v.full_image_blocks) require(block_ok(b), "vit.full_image_blocks", "must be < vit.depth");
  require(window_tokens > 0 && full_window_stride > 0 && full_window_stride <= window_tokens &&
              (window_tokens - full_window_stride) % 2 == 0,
          "full_window_stride", "must be <= window_tokens with an even overlap");
  require(half_window_stride > 0 && half_window_stride <= window_tokens && (window_tokens - half_window_stride) % 2 == 0,
          "half_window_stride", "must be <= window_tokens with an even overlap");
  require(stem4_channels >= 0, "stem4_channels", "must be >= 0 (0 = no quarter stem)");
  require(fusion_dim > 0 && feature_dim > 0 && hidden_dim > 0, "fusion_dim/feature_dim/hidden_dim", "must be positive");
  require(groups > 0 && feature_dim % groups == 0, "groups", "must divide feature_dim");
  require(latent_tokens > 0 && latent_dim > 0 && embed_dim > 0, "latent_tokens/latent_dim/embed_dim", "must be positive");
  require(attention_heads > 0 && latent_dim % attention_heads == 0 && query_dim % attention_heads == 0,
          "attention_heads", "must divide latent_dim and query_dim");
  require(embed_dim % 4 == 0 && (2 * embed_dim) % 4 == 0, "embed_dim", "must be a multiple of 4");
  require(patch_stride >= 2 && (patch_stride & (patch_stride - 1)) == 0 && embed_dim % (patch_stride / 2) == 0,
          "patch_stride", "must be a power of two >= 2 with embed_dim divisible by patch_stride / 2");
  require(query_dim % 2 == 0, "query_dim", "must be even");
  require(context_dim > 0 && (latent_dim + context_dim) % 4 == 0, "context_dim", "latent_dim + context_dim must be a multiple of 4");
  require(lsa_window > 0 && 8 % lsa_window == 0, "lsa_window", "must divide 8 (1/4-scale grids are multiples of 8)");
  require(gsa_ratio > 0 && 8 % gsa_ratio == 0, "gsa_ratio", "must divide 8");
  require(mlp_ratio > 0 && num_bab > 0, "mlp_ratio/num_bab", "must be positive");
  require(radius > 0 && levels > 0 && levels <= 3, "radius/levels", "radius > 0, 1 <= levels <= 3");
  require(motion_dim >= 2 && motion_branch_dim > 0 && head_dim > 0, "motion_dim/motion_branch_dim/head_dim",
          "motion_dim >= 2 (features + the disparity), the others positive");
  require(hidden_dim % 16 == 0, "hidden_dim", "must be a multiple of 16 (channel attention reduction)");
  require(trainable_last_blocks >= 0 && trainable_last_blocks <= v.depth, "trainable_last_blocks", "must be in [0, vit.depth]");
  require(max_disparity_train > 0 && max_disparity_train % 32 == 0, "max_disparity_train", "must be a positive multiple of 32");
}

ModelConfig model_config_from_json(const std::string& text, const std::string& source) {
  try {
    const auto j = parse_json(text);
    if (!j.is_object()) throw std::runtime_error("top level is not an object");
    ModelConfig c;
    c.name = j.string_or("name", c.name);
    if (const auto* v = j.find("vit")) read_vit(*v, c.vit);
    for_each_int_field(c, [&](const char* key, int64_t& field) { field = j.int_or(key, field); });
    c.gru_context_bias = j.bool_or("gru_context_bias", c.gru_context_bias);
    c.validate();
    return c;
  } catch (const std::exception& e) {
    throw std::runtime_error(source + ": " + e.what());
  }
}

std::string model_config_to_json(const ModelConfig& config) {
  ModelConfig c = config;
  JsonValue j = JsonValue::object();
  j["name"] = c.name;
  j["vit"] = vit_to_json(c.vit);
  for_each_int_field(c, [&](const char* key, int64_t& field) { j[key] = field; });
  j["gru_context_bias"] = c.gru_context_bias;
  return dump_json(j, 2);
}

std::vector<std::string> builtin_config_names() {
  return {"tiny", "tiny_fast", "tiny_live", "vits", "vitb", "vitl", "vitg"};
}

ModelConfig load_builtin_config(const std::string& name) {
  std::string tried;
  for (const auto& dir : share_directories()) {
    const auto path = dir + "/config/models/" + name + ".json";
    std::ifstream in(path);
    if (!in) {
      tried += " " + path;
      continue;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    return model_config_from_json(ss.str(), path);
  }
  std::string names;
  for (const auto& n : builtin_config_names()) names += " " + n;
  throw std::runtime_error("unknown model configuration '" + name + "' (known:" + names + "; looked for" + tried +
                           ")");
}

}  // namespace mlg_stereo
