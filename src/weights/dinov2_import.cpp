#include "mlg_stereo/weights/dinov2_import.hpp"

#include <cmath>
#include <fstream>
#include <optional>
#include <set>
#include <vector>

#include "detail.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "mlg_stereo/weights/torch_checkpoint.hpp"

namespace mlg_stereo {
namespace {

constexpr int64_t kPatch = 14;
constexpr size_t kMaxListed = 20;

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }
bool ends_with(const std::string& s, const std::string& p) {
  return s.size() >= p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (;;) {
    const size_t dot = s.find('.', start);
    parts.push_back(s.substr(start, dot - start));
    if (dot == std::string::npos) return parts;
    start = dot + 1;
  }
}

std::string join(const std::vector<std::string>& parts, size_t from) {
  std::string s;
  for (size_t i = from; i < parts.size(); ++i) s += (i > from ? "." : "") + parts[i];
  return s;
}

// A block index: plain decimal digits, no sign, bounded.
std::optional<int64_t> index_of(const std::string& s) {
  if (s.empty() || s.size() > 6) return std::nullopt;
  for (const char c : s)
    if (c < '0' || c > '9') return std::nullopt;
  return std::stoll(s);
}

std::string list_lines(const std::vector<std::string>& items) {
  std::string s;
  for (size_t i = 0; i < items.size() && i < kMaxListed; ++i) s += "\n  " + items[i];
  if (items.size() > kMaxListed) s += "\n  ... and " + std::to_string(items.size() - kMaxListed) + " more";
  return s;
}

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::runtime_error(source + ": DINOv2 weights: " + what);
}

// ---------------------------------------------------------------------------------------------- official

TensorMap official_from(const TensorMap& stripped, const std::string& source) {
  bool chunked = false;
  for (const auto& kv : stripped) {
    const auto p = split(kv.first);
    if (p.size() > 3 && p[0] == "blocks" && index_of(p[1]) && index_of(p[2])) chunked = true;
  }
  if (!chunked) return stripped;
  // block_chunks > 0 names blocks.CHUNK.N.*, with N counted over all blocks: dropping CHUNK gives blocks.N.*.
  TensorMap out;
  for (const auto& [key, t] : stripped) {
    auto p = split(key);
    std::string name = key;
    if (p[0] == "blocks") {
      if (p.size() < 4 || !index_of(p[1]) || !index_of(p[2])) fail(source, "key " + key + " is not blocks.CHUNK.N.*");
      name = "blocks." + p[2] + "." + join(p, 3);
    }
    if (out.count(name)) fail(source, "two chunked keys map to " + name);
    out[name] = t;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------- Hugging Face

std::optional<std::string> hf_top_level(const std::string& key) {
  static const std::map<std::string, std::string> names = {
      {"embeddings.cls_token", "cls_token"},
      {"embeddings.mask_token", "mask_token"},
      {"embeddings.position_embeddings", "pos_embed"},
      {"embeddings.register_tokens", "register_tokens"},
      {"embeddings.patch_embeddings.projection.weight", "patch_embed.proj.weight"},
      {"embeddings.patch_embeddings.projection.bias", "patch_embed.proj.bias"},
      {"layernorm.weight", "norm.weight"},
      {"layernorm.bias", "norm.bias"},
  };
  auto it = names.find(key);
  if (it == names.end()) return std::nullopt;
  return it->second;
}

// Renames the part of a layer key after "encoder.layer.N."; q/k/v are handled by the caller.
std::optional<std::string> hf_block_part(const std::string& rest) {
  static const std::vector<std::pair<std::string, std::string>> prefixes = {
      {"norm1.", "norm1."},
      {"norm2.", "norm2."},
      {"attention.output.dense.", "attn.proj."},
      {"mlp.fc1.", "mlp.fc1."},
      {"mlp.fc2.", "mlp.fc2."},
      {"mlp.weights_in.", "mlp.w12."},
      {"mlp.weights_out.", "mlp.w3."},
  };
  if (rest == "layer_scale1.lambda1") return std::string("ls1.gamma");
  if (rest == "layer_scale2.lambda1") return std::string("ls2.gamma");
  for (const auto& [from, to] : prefixes) {
    const std::string param = rest.substr(std::min(rest.size(), from.size()));
    if (starts_with(rest, from) && (param == "weight" || param == "bias")) return to + param;
  }
  return std::nullopt;
}

// q, k, v rows [0:D], [D:2D], [2D:3D] of attn.qkv.{weight,bias}.
void fuse_qkv(const std::map<std::string, torch::Tensor>& parts, const std::string& layer, const std::string& block,
              TensorMap& out, const std::string& source) {
  for (const char* param : {"weight", "bias"}) {
    std::vector<torch::Tensor> qkv;
    std::vector<std::string> absent;
    for (const char* role : {"query", "key", "value"}) {
      auto it = parts.find(std::string(role) + "." + param);
      if (it == parts.end()) absent.push_back(layer + "attention.attention." + role + "." + param);
      else qkv.push_back(it->second);
    }
    if (qkv.empty()) continue;  // reported as a missing attn.qkv key by the validation
    if (!absent.empty()) fail(source, "missing key " + absent.front());
    for (size_t i = 1; i < 3; ++i)
      if (qkv[i].sizes() != qkv[0].sizes())
        fail(source, layer + "attention.attention.{query,key,value}." + param + " differ in shape: " +
                         detail::shape_string(qkv[0].sizes()) + " vs " + detail::shape_string(qkv[i].sizes()));
    out[block + "attn.qkv." + param] = torch::cat(qkv, 0);
  }
}

TensorMap official_from_hf(const TensorMap& stripped, const std::string& source) {
  TensorMap out;
  std::map<int64_t, std::map<std::string, torch::Tensor>> qkv_parts;  // layer -> "query.weight" -> tensor
  for (const auto& [key, t] : stripped) {
    if (auto name = hf_top_level(key)) {
      out[*name] = t;
      continue;
    }
    const auto p = split(key);
    const auto layer = p.size() > 3 && p[0] == "encoder" && p[1] == "layer" ? index_of(p[2]) : std::nullopt;
    if (!layer) fail(source, "unrecognised Hugging Face key " + key);
    const std::string rest = join(p, 3);
    // encoder.layer.N.attention.attention.{query,key,value}.{weight,bias}: fused after the loop.
    if (p.size() == 7 && p[3] == "attention" && p[4] == "attention" &&
        (p[5] == "query" || p[5] == "key" || p[5] == "value") && (p[6] == "weight" || p[6] == "bias")) {
      qkv_parts[*layer][p[5] + "." + p[6]] = t;
      continue;
    }
    const auto part = hf_block_part(rest);
    if (!part) fail(source, "unrecognised Hugging Face key " + key);
    out["blocks." + std::to_string(*layer) + "." + *part] = t;
  }
  for (const auto& [layer, parts] : qkv_parts)
    fuse_qkv(parts, "encoder.layer." + std::to_string(layer) + ".", "blocks." + std::to_string(layer) + ".", out, source);
  return out;
}

// ---------------------------------------------------------------------------------------------- validation

class ShapeChecker {
 public:
  explicit ShapeChecker(const TensorMap& t) : tensors_(t) {}

  // Records a problem when the key is absent (unless optional) or has another shape.
  bool expect(const std::string& key, std::vector<int64_t> shape, bool optional = false) {
    known_.insert(key);
    auto it = tensors_.find(key);
    if (it == tensors_.end()) {
      if (!optional) problems_.push_back("missing key " + key + " (expected " + detail::shape_string(shape) + ")");
      return false;
    }
    if (it->second.sizes() != c10::IntArrayRef(shape)) {
      problems_.push_back(key + ": expected " + detail::shape_string(shape) + ", found " +
                          detail::shape_string(it->second.sizes()));
      return false;
    }
    return true;
  }

  void report(const std::string& source) {
    for (const auto& kv : tensors_)
      if (!known_.count(kv.first)) problems_.push_back("unexpected key " + kv.first);
    if (!problems_.empty())
      fail(source, std::to_string(problems_.size()) + " problem(s):" + list_lines(problems_));
  }

 private:
  const TensorMap& tensors_;
  std::set<std::string> known_;
  std::vector<std::string> problems_;
};

int64_t dim_of(const TensorMap& t, const std::string& source) {
  auto it = t.find("cls_token");
  if (it == t.end()) fail(source, "missing key cls_token");
  const auto s = it->second.sizes();
  if (s.size() != 3 || s[0] != 1 || s[1] != 1 || s[2] < 1)
    fail(source, "cls_token: expected [1, 1, D], found " + detail::shape_string(s));
  return s[2];
}

int64_t grid_of(const TensorMap& t, int64_t dim, const std::string& source) {
  auto it = t.find("pos_embed");
  if (it == t.end()) fail(source, "missing key pos_embed");
  const auto s = it->second.sizes();
  const int64_t g = s.size() == 3 ? static_cast<int64_t>(std::llround(std::sqrt(double(std::max<int64_t>(s[1] - 1, 0))))) : 0;
  if (s.size() != 3 || s[0] != 1 || s[2] != dim || g < 1 || g * g + 1 != s[1])
    fail(source, "pos_embed: expected [1, 1 + G*G, " + std::to_string(dim) + "], found " + detail::shape_string(s));
  return g;
}

int64_t depth_of(const TensorMap& t, const std::string& source) {
  std::set<int64_t> blocks;
  for (const auto& kv : t) {
    const auto p = split(kv.first);
    if (p.size() > 2 && p[0] == "blocks")
      if (auto i = index_of(p[1])) blocks.insert(*i);
  }
  if (blocks.empty()) fail(source, "no blocks.N.* keys");
  const int64_t depth = *blocks.rbegin() + 1;
  for (int64_t i = 0; i < depth; ++i)
    if (!blocks.count(i)) fail(source, "block " + std::to_string(i) + " is missing (found blocks up to " +
                                       std::to_string(depth - 1) + ")");
  return depth;
}

void expect_block(ShapeChecker& c, int64_t i, int64_t d, bool swiglu) {
  const std::string b = "blocks." + std::to_string(i) + ".";
  for (const char* norm : {"norm1.", "norm2."}) {
    c.expect(b + norm + "weight", {d});
    c.expect(b + norm + "bias", {d});
  }
  c.expect(b + "attn.qkv.weight", {3 * d, d});
  c.expect(b + "attn.qkv.bias", {3 * d});
  c.expect(b + "attn.proj.weight", {d, d});
  c.expect(b + "attn.proj.bias", {d});
  c.expect(b + "ls1.gamma", {d});
  c.expect(b + "ls2.gamma", {d});
  if (swiglu) {
    const int64_t h = (4 * d * 2 / 3 + 7) / 8 * 8;  // SwiGLUFFNFused's hidden width
    c.expect(b + "mlp.w12.weight", {2 * h, d});
    c.expect(b + "mlp.w12.bias", {2 * h});
    c.expect(b + "mlp.w3.weight", {d, h});
    c.expect(b + "mlp.w3.bias", {d});
  } else {
    c.expect(b + "mlp.fc1.weight", {4 * d, d});
    c.expect(b + "mlp.fc1.bias", {4 * d});
    c.expect(b + "mlp.fc2.weight", {d, 4 * d});
    c.expect(b + "mlp.fc2.bias", {d});
  }
}

// The key prefix in front of the backbone ("", "backbone.", "module.", "dinov2.", ...) and whether it is HF.
std::pair<std::string, bool> find_layout(const TensorMap& source, const std::string& name) {
  std::vector<std::string> hits;
  for (const auto& kv : source)
    if (kv.first == "cls_token" || ends_with(kv.first, ".cls_token")) hits.push_back(kv.first);
  if (hits.empty()) {
    std::vector<std::string> first;
    for (const auto& kv : source) first.push_back(kv.first);
    fail(name, "no cls_token key; not a DINOv2 checkpoint? Its keys:" + list_lines(first));
  }
  if (hits.size() > 1) fail(name, "several backbones (cls_token keys):" + list_lines(hits));
  std::string prefix = hits[0].substr(0, hits[0].size() - std::string("cls_token").size());
  const bool hf = ends_with(prefix, "embeddings.");
  if (hf) prefix.resize(prefix.size() - std::string("embeddings.").size());
  return {prefix, hf};
}

}  // namespace

Dinov2Info inspect_dinov2(const TensorMap& official, const std::string& source) {
  Dinov2Info info;
  info.dim = dim_of(official, source);
  info.pos_grid = grid_of(official, info.dim, source);
  info.depth = depth_of(official, source);
  info.heads_hint = std::max<int64_t>(1, info.dim / 64);
  info.swiglu = official.count("blocks.0.mlp.w12.weight") > 0;
  const int64_t d = info.dim;

  ShapeChecker c(official);
  c.expect("cls_token", {1, 1, d});
  c.expect("pos_embed", {1, info.pos_grid * info.pos_grid + 1, d});
  c.expect("mask_token", {1, d}, /*optional=*/true);
  if (auto it = official.find("register_tokens"); it != official.end()) {
    const auto s = it->second.sizes();
    info.num_registers = s.size() == 3 && s[1] >= 1 ? s[1] : 1;
    c.expect("register_tokens", {1, info.num_registers, d});
  }
  c.expect("patch_embed.proj.weight", {d, 3, kPatch, kPatch});
  c.expect("patch_embed.proj.bias", {d});
  for (int64_t i = 0; i < info.depth; ++i) expect_block(c, i, d, info.swiglu);
  c.expect("norm.weight", {d});
  c.expect("norm.bias", {d});
  c.report(source);
  return info;
}

TensorMap dinov2_to_official(const TensorMap& source, const std::string& source_name) {
  const auto [prefix, hf] = find_layout(source, source_name);
  TensorMap stripped;
  for (const auto& [key, t] : source)
    if (starts_with(key, prefix)) stripped[key.substr(prefix.size())] = t;
  TensorMap out = hf ? official_from_hf(stripped, source_name) : official_from(stripped, source_name);
  inspect_dinov2(out, source_name);
  return out;
}

TensorMap load_dinov2_checkpoint(const std::string& path) {
  char magic[4] = {0, 0, 0, 0};
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(path + ": cannot open file");
    in.read(magic, 4);
  }
  const bool zip = magic[0] == 'P' && magic[1] == 'K';
  return dinov2_to_official(zip ? load_torch_checkpoint(path) : load_safetensors(path).tensors, path);
}

}  // namespace mlg_stereo
