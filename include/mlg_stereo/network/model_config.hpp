// Sizes of one MLG-Stereo network (design sections 1 and 8; docs/architecture.md), stored in every model
// file. The entries marked "free" set no weight shape: a checkpoint's weights load under any value of them.
// Every other field is fixed per checkpoint: it sets weight shapes or what the weights were trained to compute.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace mlg_stereo {

struct VitConfig {
  int64_t dim = 384;          // D
  int64_t depth = 12;
  int64_t heads = 6;          // head dim = dim / heads (64 for DINOv2)
  int64_t ffn_hidden = 1536;  // MLP hidden width; SwiGLU hidden width for G
  bool swiglu = false;        // G/14 uses SwiGLU (w12, w3)
  int64_t num_registers = 0;  // 4 for the *_reg4 checkpoints
  int64_t patch_size = 14;
  int64_t pos_grid = 37;      // stored position-embedding grid (518 px / 14)
  int64_t middle_block = 5;   // 0-based block whose output feeds the finer window level
  int64_t last_block = 11;
  std::array<int64_t, 4> full_image_blocks{{2, 5, 8, 11}};
  bool registers_antialias = true;  // _reg4 checkpoints interpolate pos_embed with antialias, offset 0
};

struct ModelConfig {
  std::string name = "vits";
  VitConfig vit;
  // MGFN
  int64_t window_tokens = 16;       // 224 px windows
  int64_t full_window_stride = 12;  // 25% overlap
  int64_t half_window_stride = 8;   // 50% overlap
  int64_t fusion_dim = 256;         // Df
  int64_t feature_dim = 128;        // dim: image-feature channels at all four levels
  int64_t hidden_dim = 128;         // Ch: GRU hidden and context channels
  int64_t full_image_max_tokens = 0;  // free: cap on the full-image pass (0 = none)
  // IGEV's stem_4 fused into the 1/4 matching features (quarter_stem.hpp); 0 = none, as the design says.
  int64_t stem4_channels = 0;
  // LGCV
  int64_t groups = 8;
  int64_t latent_tokens = 8;  // L
  int64_t latent_dim = 128;   // C
  int64_t embed_dim = 64;     // Ce: GAPC token dim is 2 * Ce
  int64_t patch_stride = 8;   // s_p: disparities per GAPC token (log2(s_p) strided convs)
  int64_t attention_heads = 8;
  int64_t mlp_ratio = 4;
  int64_t num_bab = 3;
  int64_t lsa_window = 8;     // free (no weight depends on it), though the weights were trained at one window
  int64_t gsa_ratio = 8;      // sub-sampling conv kernel
  int64_t context_dim = 64;   // Cctx, left features concatenated into LSA/GSA queries and keys
  // LGRU
  int64_t query_dim = 64;     // Cq
  int64_t radius = 4;
  int64_t levels = 2;
  bool gru_context_bias = true;  // paper's c_z, c_r, c_h biases; false = Selective-IGEV's concatenation
  // IGEV's fixed widths, configurable here so a lighter CPU model can narrow them (fixed per checkpoint: they
  // set weight shapes; files written before these fields existed get IGEV's values).
  int64_t motion_dim = 128;        // motion encoder output: motion_dim - 1 features + the disparity
  int64_t motion_branch_dim = 64;  // its correlation and disparity paths
  int64_t head_dim = 256;          // disparity head's hidden width
  // Training (free: no weight shape depends on them)
  int64_t trainable_last_blocks = 3;  // ceil(depth / 4): the default of train's --backbone-blocks
  int64_t max_disparity_train = 192;  // parsed and validated, not read by the trainer or the matchers

  // Width of the lookup result: levels * (groups + 1) * (2R + 1) = 162 by default.
  int64_t lookup_channels() const { return levels * (groups + 1) * (2 * radius + 1); }
  // Throws std::invalid_argument naming the first inconsistent field.
  void validate() const;
};

// The names shipped in config/models/ (vits, vitb, vitl, vitg, tiny, tiny_fast).
std::vector<std::string> builtin_config_names();
// Reads config/models/NAME.json from the share directories. Throws naming the file or the name.
ModelConfig load_builtin_config(const std::string& name);
ModelConfig model_config_from_json(const std::string& text, const std::string& source);
std::string model_config_to_json(const ModelConfig& config);

}  // namespace mlg_stereo
