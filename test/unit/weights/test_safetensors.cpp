#include <cstring>
#include <fstream>
#include <limits>
#include <random>

#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "checkpoint_builders.hpp"

namespace mlg_stereo {
namespace {

using test::expect_error;
using test::le_bytes;
using test::temp_path;

bool bit_equal(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.scalar_type() != b.scalar_type() || a.sizes() != b.sizes()) return false;
  const torch::Tensor ca = a.contiguous(), cb = b.contiguous();
  return std::memcmp(ca.data_ptr(), cb.data_ptr(), ca.nbytes()) == 0;
}

// A file made of an explicit header length, header text and data bytes.
std::string crafted(const std::string& name, const std::string& header, const std::string& data,
                    uint64_t header_len = UINT64_MAX) {
  const std::string path = temp_path(name);
  test::write_file(path, le_bytes(header_len == UINT64_MAX ? header.size() : header_len, 8) + header + data);
  return path;
}

TEST(Safetensors, RoundTripEveryDtypeBitExact) {
  torch::manual_seed(1);
  const float inf = std::numeric_limits<float>::infinity();
  const torch::Tensor specials = torch::tensor({0.f, -0.f, inf, -inf, std::nanf(""), 1e-40f, 3.14159f});
  TensorMap tensors = {
      {"f64", torch::randn({3, 4}, torch::kDouble)},
      {"f32", torch::randn({2, 3, 4})},
      {"f32_specials", specials},
      {"f16", torch::randn({5, 7}).to(torch::kHalf)},
      {"f16_specials", specials.to(torch::kHalf)},
      {"bf16", torch::randn({6, 2}).to(torch::kBFloat16)},
      {"bf16_specials", specials.to(torch::kBFloat16)},
      {"i64", torch::tensor({std::numeric_limits<int64_t>::min(), int64_t(0), std::numeric_limits<int64_t>::max()})},
      {"i32", torch::randint(-100000, 100000, {9}, torch::kInt)},
      {"i16", torch::randint(-30000, 30000, {4, 4}, torch::kShort)},
      {"i8", torch::randint(-128, 128, {10}, torch::kChar)},
      {"u8", torch::randint(0, 256, {3, 3}, torch::kByte)},
      {"bool", torch::rand({11}) > 0.5},
      {"scalar", torch::tensor(4.25)},
      {"empty", torch::zeros({0, 5})},
      {"transposed", torch::randn({3, 5}).t()},  // written as a contiguous copy
  };
  const std::map<std::string, std::string> metadata = {
      {"format", "pt"}, {"config", "{\"dim\": 384, \"name\": \"q\\\"uote\"}"}, {"unicode", "\xc3\xa9t\xc3\xa9 \xe2\x9c\x93"}};
  const std::string path = temp_path("roundtrip.safetensors");
  save_safetensors(path, tensors, metadata);

  const SafetensorsFile loaded = load_safetensors(path);
  EXPECT_EQ(loaded.metadata, metadata);
  ASSERT_EQ(loaded.tensors.size(), tensors.size());
  for (const auto& [name, t] : tensors) {
    ASSERT_TRUE(loaded.tensors.count(name)) << name;
    EXPECT_TRUE(bit_equal(loaded.tensors.at(name), t)) << name;
    EXPECT_TRUE(loaded.tensors.at(name).is_contiguous()) << name;
  }
}

TEST(Safetensors, HeaderIsStandard) {
  const std::string path = temp_path("layout.safetensors");
  save_safetensors(path, {{"b", torch::ones({2}, torch::kHalf)}, {"a", torch::zeros({3})}}, {{"k", "v"}});
  const std::string bytes = test::read_file(path);
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[size_t(i)]);
  EXPECT_EQ((8 + n) % 8, 0u);  // data 8-byte aligned, padded with spaces
  EXPECT_EQ(bytes.size(), 8 + n + 3 * 4 + 2 * 2);
  const JsonValue header = parse_json(bytes.substr(8, n));
  EXPECT_EQ(header.at("__metadata__").at("k").as_string(), "v");
  EXPECT_EQ(header.at("a").at("dtype").as_string(), "F32");
  EXPECT_EQ(header.at("a").at("shape").at(0).as_int(), 3);
  const auto& offsets = header.at("b").at("data_offsets");
  EXPECT_EQ(offsets.at(1).as_int() - offsets.at(0).as_int(), 4);
}

TEST(Safetensors, NoMetadataGivesEmptyMap) {
  const std::string path = temp_path("nometa.safetensors");
  save_safetensors(path, {{"x", torch::ones({1})}});
  EXPECT_TRUE(load_safetensors(path).metadata.empty());
}

TEST(Safetensors, UnsupportedDtypeOnSaveThrows) {
  const std::string path = temp_path("complex.safetensors");
  expect_error([&] { save_safetensors(path, {{"z", torch::zeros({2}, torch::kComplexFloat)}}); }, path, {"\"z\""});
}

TEST(Safetensors, MissingFileThrows) {
  const std::string path = temp_path("does_not_exist.safetensors");
  expect_error([&] { load_safetensors(path); }, path, {"cannot open"});
}

TEST(Safetensors, TooShortFileThrows) {
  const std::string path = temp_path("short.safetensors");
  test::write_file(path, "abc");
  expect_error([&] { load_safetensors(path); }, path, {"too short"});
}

TEST(Safetensors, HeaderLengthBeyondFileThrows) {
  const std::string path = crafted("hdr_beyond.safetensors", "{}", "", 5000);
  expect_error([&] { load_safetensors(path); }, path, {"header length 5000", "exceeds the file size"});
}

TEST(Safetensors, HugeHeaderLengthThrows) {
  const std::string path = crafted("hdr_huge.safetensors", "{}", "", uint64_t(200) << 20);
  expect_error([&] { load_safetensors(path); }, path, {"exceeds the limit"});
}

TEST(Safetensors, InvalidJsonThrows) {
  const std::string path = crafted("badjson.safetensors", "{\"a\": {\"dtype\": F32}}", "");
  expect_error([&] { load_safetensors(path); }, path, {"invalid safetensors header", "at byte 16"});
}

TEST(Safetensors, NonObjectHeaderThrows) {
  const std::string path = crafted("array.safetensors", "[1, 2]", "");
  expect_error([&] { load_safetensors(path); }, path, {"must start with '{'"});
}

TEST(Safetensors, DeeplyNestedHeaderThrows) {
  const std::string path = crafted("deep.safetensors", "{\"a\": " + std::string(100000, '['), "");
  expect_error([&] { load_safetensors(path); }, path, {"nesting deeper"});
}

TEST(Safetensors, UnknownDtypeThrows) {
  const std::string path =
      crafted("dtype.safetensors", R"({"w": {"dtype": "F8_E4M3", "shape": [1], "data_offsets": [0, 1]}})", "x");
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "unsupported dtype \"F8_E4M3\""});
}

TEST(Safetensors, MissingFieldThrows) {
  const std::string path = crafted("nofield.safetensors", R"({"w": {"dtype": "F32", "shape": [1]}})", "abcd");
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "data_offsets"});
}

TEST(Safetensors, OffsetsOutOfRangeThrow) {
  const std::string path =
      crafted("range.safetensors", R"({"w": {"dtype": "F32", "shape": [4], "data_offsets": [0, 16]}})", "abcd");
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "out of range"});
}

TEST(Safetensors, ReversedOffsetsThrow) {
  const std::string path =
      crafted("reversed.safetensors", R"({"w": {"dtype": "U8", "shape": [0], "data_offsets": [3, 1]}})", "abcd");
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "out of range"});
}

TEST(Safetensors, OverlappingOffsetsThrow) {
  const std::string path = crafted("overlap.safetensors",
                                   R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]},
                                       "b": {"dtype": "F32", "shape": [2], "data_offsets": [4, 12]}})",
                                   std::string(12, 'x'));
  expect_error([&] { load_safetensors(path); }, path, {"\"a\"", "\"b\"", "overlap"});
}

TEST(Safetensors, GapBetweenTensorsThrows) {
  const std::string path = crafted("gap.safetensors",
                                   R"({"a": {"dtype": "U8", "shape": [2], "data_offsets": [0, 2]},
                                       "b": {"dtype": "U8", "shape": [2], "data_offsets": [3, 5]}})",
                                   std::string(5, 'x'));
  expect_error([&] { load_safetensors(path); }, path, {"1 bytes before tensor \"b\"", "contiguous"});
}

TEST(Safetensors, DataBeforeTheFirstTensorThrows) {
  const std::string path = crafted("lead.safetensors",
                                   R"({"a": {"dtype": "U8", "shape": [2], "data_offsets": [2, 4]}})",
                                   std::string(4, 'x'));
  expect_error([&] { load_safetensors(path); }, path, {"2 bytes before tensor \"a\""});
}

TEST(Safetensors, TrailingBytesThrow) {
  const std::string path = crafted("trailing.safetensors",
                                   R"({"a": {"dtype": "U8", "shape": [2], "data_offsets": [0, 2]}})",
                                   std::string(3, 'x'));
  expect_error([&] { load_safetensors(path); }, path, {"1 trailing bytes"});
}

TEST(Safetensors, HeaderNotStartingWithBraceThrows) {
  // The reference reader requires '{' first; padding spaces may only follow the JSON.
  const std::string path = crafted("lead_space.safetensors", R"( {})", "");
  expect_error([&] { load_safetensors(path); }, path, {"must start with '{'"});
  EXPECT_NO_THROW(load_safetensors(crafted("trail_space.safetensors", "{}   ", "")));
}

TEST(Safetensors, SaveReplacesTheFileAndLeavesNoPartial) {
  const std::string path = temp_path("replace.safetensors");
  save_safetensors(path, {{"w", torch::ones({3})}});
  save_safetensors(path, {{"w", torch::zeros({5})}});
  EXPECT_EQ(load_safetensors(path).tensors.at("w").numel(), 5);
  EXPECT_FALSE(std::ifstream(path + ".partial").good());
  expect_error([&] { save_safetensors("/nonexistent_folder/x.safetensors", {{"w", torch::ones({1})}}); },
               "/nonexistent_folder/x.safetensors", {"cannot open", "No such file"});
}

TEST(Safetensors, SizeNotMatchingShapeThrows) {
  const std::string path =
      crafted("mismatch.safetensors", R"({"w": {"dtype": "F32", "shape": [2, 2], "data_offsets": [0, 12]}})",
              std::string(12, 'x'));
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "[2, 2]", "needs 16 bytes", "span 12"});
}

TEST(Safetensors, NegativeShapeThrows) {
  const std::string path =
      crafted("negative.safetensors", R"({"w": {"dtype": "F32", "shape": [-1], "data_offsets": [0, 4]}})", "abcd");
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "non-negative"});
}

TEST(Safetensors, OverflowingShapeThrows) {
  const std::string path = crafted(
      "overflow.safetensors",
      R"({"w": {"dtype": "F64", "shape": [4294967296, 4294967296, 4], "data_offsets": [0, 0]}})", "");
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "overflows"});
}

TEST(Safetensors, HugeShapeIsRejectedBeforeAllocating) {
  // 2^40 floats claimed, a few bytes present: must fail on the size check, not on a 4 TB allocation.
  const std::string path =
      crafted("huge.safetensors", R"({"w": {"dtype": "F32", "shape": [1099511627776], "data_offsets": [0, 4]}})",
              "abcd");
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "needs 4398046511104 bytes"});
}

TEST(Safetensors, TruncatedFileThrows) {
  const std::string good = temp_path("good.safetensors");
  save_safetensors(good, {{"w", torch::randn({64})}});
  const std::string bytes = test::read_file(good);
  const std::string path = temp_path("truncated.safetensors");
  test::write_file(path, bytes.substr(0, bytes.size() - 10));
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "out of range"});
}

TEST(Safetensors, NonStringMetadataThrows) {
  const std::string path = crafted("meta.safetensors", R"({"__metadata__": {"epoch": 3}})", "");
  expect_error([&] { load_safetensors(path); }, path, {"metadata \"epoch\""});
}

TEST(Safetensors, FloatOffsetsThrow) {
  const std::string path =
      crafted("floatoff.safetensors", R"({"w": {"dtype": "U8", "shape": [1], "data_offsets": [0, 1.5]}})", "ab");
  expect_error([&] { load_safetensors(path); }, path, {"\"w\"", "data_offsets"});
}

TEST(Safetensors, MutatedFilesNeverCrash) {
  const std::string good = temp_path("fuzz_base.safetensors");
  save_safetensors(good, {{"a", torch::randn({3, 4})}, {"b", torch::ones({5}, torch::kHalf)}}, {{"k", "v"}});
  const std::string base = test::read_file(good);
  std::mt19937 rng(7);
  const std::string path = temp_path("fuzz.safetensors");
  int failures = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::string bytes = base;
    const int flips = 1 + int(rng() % 3);
    for (int f = 0; f < flips; ++f) {
      // Aim most flips at the length and the JSON header, where the parsing happens.
      const size_t at = (rng() % 4) ? rng() % std::min<size_t>(bytes.size(), 160) : rng() % bytes.size();
      bytes[at] = char(rng());
    }
    test::write_file(path, bytes);
    failures += !test::error_of([&] { load_safetensors(path); }).empty();
  }
  EXPECT_GT(failures, 0);
}

TEST(Safetensors, BoolBytesAreNormalised) {
  const std::string path =
      crafted("bool.safetensors", R"({"b": {"dtype": "BOOL", "shape": [3], "data_offsets": [0, 3]}})",
              std::string("\x00\x01\x07", 3));
  const torch::Tensor b = load_safetensors(path).tensors.at("b");
  EXPECT_TRUE(torch::equal(b, torch::tensor({false, true, true})));
}

}  // namespace
}  // namespace mlg_stereo
