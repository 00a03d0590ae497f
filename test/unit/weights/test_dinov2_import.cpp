#include "mlg_stereo/weights/dinov2_import.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "mlg_stereo/weights/torch_checkpoint.hpp"
#include "checkpoint_builders.hpp"

namespace mlg_stereo {
namespace {

using test::expect_error;
using test::temp_path;

constexpr int64_t D = 32;
constexpr int64_t kSwiHidden = 88;  // (int(4 * 32 * 2 / 3) + 7) // 8 * 8

torch::Tensor r(std::vector<int64_t> shape) { return torch::randn(shape); }

// Hugging Face Dinov2Model / Dinov2WithRegistersModel keys.
TensorMap hf_weights(int64_t depth, int64_t registers, bool swiglu, const std::string& prefix = "") {
  TensorMap m;
  const std::string e = prefix + "embeddings.";
  m[e + "cls_token"] = r({1, 1, D});
  m[e + "mask_token"] = r({1, D});
  m[e + "position_embeddings"] = r({1, 17, D});
  if (registers) m[e + "register_tokens"] = r({1, registers, D});
  m[e + "patch_embeddings.projection.weight"] = r({D, 3, 14, 14});
  m[e + "patch_embeddings.projection.bias"] = r({D});
  for (int64_t i = 0; i < depth; ++i) {
    const std::string l = prefix + "encoder.layer." + std::to_string(i) + ".";
    for (const char* n : {"norm1", "norm2"}) {
      m[l + n + ".weight"] = r({D});
      m[l + n + ".bias"] = r({D});
    }
    for (const char* role : {"query", "key", "value"}) {
      m[l + "attention.attention." + role + ".weight"] = r({D, D});
      m[l + "attention.attention." + role + ".bias"] = r({D});
    }
    m[l + "attention.output.dense.weight"] = r({D, D});
    m[l + "attention.output.dense.bias"] = r({D});
    m[l + "layer_scale1.lambda1"] = r({D});
    m[l + "layer_scale2.lambda1"] = r({D});
    if (swiglu) {
      m[l + "mlp.weights_in.weight"] = r({2 * kSwiHidden, D});
      m[l + "mlp.weights_in.bias"] = r({2 * kSwiHidden});
      m[l + "mlp.weights_out.weight"] = r({D, kSwiHidden});
      m[l + "mlp.weights_out.bias"] = r({D});
    } else {
      m[l + "mlp.fc1.weight"] = r({4 * D, D});
      m[l + "mlp.fc1.bias"] = r({4 * D});
      m[l + "mlp.fc2.weight"] = r({D, 4 * D});
      m[l + "mlp.fc2.bias"] = r({D});
    }
  }
  m[prefix + "layernorm.weight"] = r({D});
  m[prefix + "layernorm.bias"] = r({D});
  return m;
}

// Official keys, optionally as block_chunks=2 (blocks.CHUNK.N) and with a prefix.
TensorMap official_weights(int64_t depth, bool chunked = false, const std::string& prefix = "") {
  TensorMap hf = dinov2_to_official(hf_weights(depth, 0, false), "hf");
  TensorMap m;
  for (const auto& [key, t] : hf) {
    std::string name = key;
    if (chunked && key.rfind("blocks.", 0) == 0) {
      const std::string rest = key.substr(7);
      const int64_t i = std::stoll(rest.substr(0, rest.find('.')));
      name = "blocks." + std::to_string(i * 2 / depth) + "." + rest;
    }
    m[prefix + name] = t;
  }
  return m;
}

TEST(Dinov2Import, HuggingFaceSafetensorsIsRenamedAndFused) {
  torch::manual_seed(3);
  TensorMap hf = hf_weights(2, 4, false, "dinov2.");
  hf["classifier.weight"] = r({10, 2 * D});  // a task head outside the backbone: ignored
  const std::string path = temp_path("hf.safetensors");
  save_safetensors(path, hf);

  const TensorMap m = load_dinov2_checkpoint(path);
  for (int64_t i = 0; i < 2; ++i) {
    const std::string l = "dinov2.encoder.layer." + std::to_string(i) + ".";
    const std::string b = "blocks." + std::to_string(i) + ".";
    const torch::Tensor w = m.at(b + "attn.qkv.weight"), bias = m.at(b + "attn.qkv.bias");
    ASSERT_EQ(w.sizes(), (std::vector<int64_t>{3 * D, D}));
    EXPECT_TRUE(torch::equal(w.slice(0, 0, D), hf.at(l + "attention.attention.query.weight")));
    EXPECT_TRUE(torch::equal(w.slice(0, D, 2 * D), hf.at(l + "attention.attention.key.weight")));
    EXPECT_TRUE(torch::equal(w.slice(0, 2 * D, 3 * D), hf.at(l + "attention.attention.value.weight")));
    EXPECT_TRUE(torch::equal(bias.slice(0, 0, D), hf.at(l + "attention.attention.query.bias")));
    EXPECT_TRUE(torch::equal(bias.slice(0, 2 * D, 3 * D), hf.at(l + "attention.attention.value.bias")));
    EXPECT_TRUE(torch::equal(m.at(b + "attn.proj.weight"), hf.at(l + "attention.output.dense.weight")));
    EXPECT_TRUE(torch::equal(m.at(b + "ls1.gamma"), hf.at(l + "layer_scale1.lambda1")));
    EXPECT_TRUE(torch::equal(m.at(b + "ls2.gamma"), hf.at(l + "layer_scale2.lambda1")));
    EXPECT_TRUE(torch::equal(m.at(b + "norm2.bias"), hf.at(l + "norm2.bias")));
    EXPECT_TRUE(torch::equal(m.at(b + "mlp.fc2.weight"), hf.at(l + "mlp.fc2.weight")));
  }
  EXPECT_TRUE(torch::equal(m.at("pos_embed"), hf.at("dinov2.embeddings.position_embeddings")));
  EXPECT_TRUE(torch::equal(m.at("register_tokens"), hf.at("dinov2.embeddings.register_tokens")));
  EXPECT_TRUE(torch::equal(m.at("patch_embed.proj.weight"), hf.at("dinov2.embeddings.patch_embeddings.projection.weight")));
  EXPECT_TRUE(torch::equal(m.at("norm.weight"), hf.at("dinov2.layernorm.weight")));
  EXPECT_EQ(m.size(), 8u + 2 * 14u);  // cls, mask, pos, registers, patch w/b, norm w/b + 14 per block

  const Dinov2Info info = inspect_dinov2(m);
  EXPECT_EQ(info.dim, D);
  EXPECT_EQ(info.depth, 2);
  EXPECT_EQ(info.heads_hint, 1);
  EXPECT_EQ(info.num_registers, 4);
  EXPECT_FALSE(info.swiglu);
  EXPECT_EQ(info.pos_grid, 4);
}

TEST(Dinov2Import, HuggingFaceSwigluBecomesW12W3) {
  const TensorMap hf = hf_weights(1, 0, true);
  const TensorMap m = dinov2_to_official(hf, "giant");
  EXPECT_TRUE(torch::equal(m.at("blocks.0.mlp.w12.weight"), hf.at("encoder.layer.0.mlp.weights_in.weight")));
  EXPECT_TRUE(torch::equal(m.at("blocks.0.mlp.w3.bias"), hf.at("encoder.layer.0.mlp.weights_out.bias")));
  const Dinov2Info info = inspect_dinov2(m);
  EXPECT_TRUE(info.swiglu);
  EXPECT_EQ(info.num_registers, 0);
}

TEST(Dinov2Import, OfficialWithPrefixPassesThrough) {
  for (const std::string prefix : {"", "module.", "backbone.", "module.backbone."}) {
    const TensorMap src = official_weights(3, false, prefix);
    const TensorMap m = dinov2_to_official(src, "official");
    ASSERT_EQ(m.size(), src.size()) << prefix;
    for (const auto& [key, t] : m) EXPECT_TRUE(torch::equal(t, src.at(prefix + key))) << prefix << key;
    EXPECT_EQ(inspect_dinov2(m).depth, 3);
  }
}

TEST(Dinov2Import, BlockChunksAreDropped) {
  const TensorMap src = official_weights(4, true, "backbone.");
  ASSERT_TRUE(src.count("backbone.blocks.1.3.attn.qkv.weight"));
  TensorMap with_head = src;
  with_head["dino_head.mlp.0.weight"] = r({8, D});  // outside the backbone prefix: ignored
  const TensorMap m = dinov2_to_official(with_head, "chunked");
  EXPECT_TRUE(torch::equal(m.at("blocks.3.attn.qkv.weight"), src.at("backbone.blocks.1.3.attn.qkv.weight")));
  EXPECT_TRUE(torch::equal(m.at("blocks.0.mlp.fc1.bias"), src.at("backbone.blocks.0.0.mlp.fc1.bias")));
  EXPECT_EQ(inspect_dinov2(m).depth, 4);
}

TEST(Dinov2Import, PythonCheckpointsConvert) {
  MLG_REQUIRE_PYTHON_TORCH();
  const std::string dir = test::python_checkpoints().dir;
  const TensorMap plain = load_dinov2_checkpoint(dir + "/plain.pth");
  EXPECT_EQ(inspect_dinov2(plain).depth, 2);
  EXPECT_EQ(inspect_dinov2(plain).num_registers, 0);
  const TensorMap reg = load_dinov2_checkpoint(dir + "/reg4.pth");
  EXPECT_EQ(inspect_dinov2(reg).num_registers, 4);
  const TensorMap nested = load_dinov2_checkpoint(dir + "/nested.pth");
  EXPECT_EQ(inspect_dinov2(nested).pos_grid, 4);

  const TensorMap chunked = load_dinov2_checkpoint(dir + "/chunked.pth");
  const torch::Tensor& qkv = chunked.at("blocks.1.attn.qkv.weight");
  EXPECT_TRUE(torch::equal(qkv, test::python_tensor("chunked", "blocks.1.1.attn.qkv.weight", qkv)));
  const torch::Tensor& fc1 = chunked.at("blocks.0.mlp.fc1.weight");
  EXPECT_TRUE(torch::equal(fc1, test::python_tensor("chunked", "blocks.0.0.mlp.fc1.weight", fc1)));
}

TEST(Dinov2Import, WrongShapeNamesKeyExpectedAndFound) {
  TensorMap src = official_weights(2);
  src["blocks.1.attn.qkv.weight"] = r({95, D});
  expect_error([&] { dinov2_to_official(src, "bad.pth"); }, "bad.pth",
               {"blocks.1.attn.qkv.weight: expected [96, 32], found [95, 32]"});
}

TEST(Dinov2Import, MissingAndUnexpectedKeysAreAllListed) {
  TensorMap src = official_weights(2);
  src.erase("blocks.0.ls2.gamma");
  src.erase("norm.bias");
  src["blocks.0.attn.extra"] = r({1});
  expect_error([&] { dinov2_to_official(src, "bad.pth"); }, "bad.pth",
               {"3 problem(s)", "missing key blocks.0.ls2.gamma", "missing key norm.bias",
                "unexpected key blocks.0.attn.extra"});
}

TEST(Dinov2Import, LongProblemListsAreTruncated) {
  TensorMap src = official_weights(4);
  for (auto& [key, t] : src)
    if (key != "cls_token" && key != "pos_embed") t = r({1});
  expect_error([&] { dinov2_to_official(src, "bad.pth"); }, "bad.pth", {"... and", "more"});
}

TEST(Dinov2Import, MissingBlockThrows) {
  TensorMap src;
  for (const auto& [key, t] : official_weights(3))
    if (key.rfind("blocks.1.", 0) != 0) src[key] = t;
  expect_error([&] { dinov2_to_official(src, "gap.pth"); }, "gap.pth", {"block 1 is missing"});
}

TEST(Dinov2Import, NonSquarePositionGridThrows) {
  TensorMap src = official_weights(1);
  src["pos_embed"] = r({1, 18, D});
  expect_error([&] { dinov2_to_official(src, "pos.pth"); }, "pos.pth", {"pos_embed", "[1, 18, 32]"});
}

TEST(Dinov2Import, NotDinov2Throws) {
  const TensorMap src = {{"conv.weight", r({3, 3})}};
  expect_error([&] { dinov2_to_official(src, "other.pth"); }, "other.pth", {"no cls_token", "conv.weight"});
}

TEST(Dinov2Import, TwoBackbonesAreAmbiguous) {
  TensorMap src = official_weights(1, false, "teacher.");
  for (const auto& [key, t] : official_weights(1, false, "student.")) src[key] = t;
  expect_error([&] { dinov2_to_official(src, "both.pth"); }, "both.pth", {"several backbones", "student.cls_token"});
}

TEST(Dinov2Import, UnknownHuggingFaceKeyThrows) {
  TensorMap src = hf_weights(1, 0, false);
  src["encoder.layer.0.attention.attention.rotary.weight"] = r({D});
  expect_error([&] { dinov2_to_official(src, "hf.bin"); }, "hf.bin",
               {"unrecognised Hugging Face key encoder.layer.0.attention.attention.rotary.weight"});
}

TEST(Dinov2Import, IncompleteHuggingFaceQkvThrows) {
  TensorMap src = hf_weights(1, 0, false);
  src.erase("encoder.layer.0.attention.attention.value.weight");
  expect_error([&] { dinov2_to_official(src, "hf.bin"); }, "hf.bin",
               {"missing key encoder.layer.0.attention.attention.value.weight"});
}

TEST(Dinov2Import, LoaderPicksFormatByMagic) {
  const std::string path = temp_path("official.safetensors");
  save_safetensors(path, official_weights(1));
  EXPECT_EQ(inspect_dinov2(load_dinov2_checkpoint(path)).depth, 1);
  const std::string junk = temp_path("junk.pth");
  test::write_file(junk, "PK\x03\x04 not really a zip");
  expect_error([&] { load_dinov2_checkpoint(junk); }, junk, {"zip"});
}

}  // namespace
}  // namespace mlg_stereo
