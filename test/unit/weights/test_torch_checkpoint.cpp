#include <cstring>
#include <random>

#include "mlg_stereo/weights/pickle_reader.hpp"
#include "mlg_stereo/weights/torch_checkpoint.hpp"
#include "mlg_stereo/weights/zip_reader.hpp"
#include "checkpoint_builders.hpp"

namespace mlg_stereo {
namespace {

using test::expect_error;
using test::make_zip;
using test::PickleBuilder;
using test::temp_path;
using test::tensor_zip;
using test::write_file;

std::string floats(const std::vector<float>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
}

std::string write_zip_file(const std::string& name, const std::string& bytes) {
  const std::string path = temp_path(name);
  write_file(path, bytes);
  return path;
}

// key -> shape, from the index.txt that the Python script wrote next to the raw tensors.
std::map<std::string, std::vector<int64_t>> python_index(const std::string& name) {
  std::istringstream in(test::read_file(test::python_checkpoints().dir + "/" + name + "/index.txt"));
  std::map<std::string, std::vector<int64_t>> index;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string key, dtype;
    fields >> key >> dtype;
    std::vector<int64_t> shape;
    for (int64_t d; fields >> d;) shape.push_back(d);
    index[key] = shape;
  }
  return index;
}

void expect_matches_python(const std::string& name, const TensorMap& loaded) {
  const auto index = python_index(name);
  ASSERT_FALSE(index.empty());
  ASSERT_EQ(loaded.size(), index.size());
  for (const auto& [key, shape] : index) {
    ASSERT_TRUE(loaded.count(key)) << key;
    const torch::Tensor t = loaded.at(key).contiguous();
    EXPECT_EQ(t.sizes(), c10::IntArrayRef(shape)) << key;
    EXPECT_EQ(t.device(), torch::Device(torch::kCPU));
    const torch::Tensor expected = test::python_tensor(name, key, t);
    EXPECT_EQ(std::memcmp(t.data_ptr(), expected.data_ptr(), t.nbytes()), 0) << name << ": values differ for " << key;
  }
}

TEST(TorchCheckpoint, LoadsPythonStateDict) {
  MLG_REQUIRE_PYTHON_TORCH();
  const std::string dir = test::python_checkpoints().dir;
  const TensorMap plain = load_torch_checkpoint(dir + "/plain.pth");
  expect_matches_python("plain", plain);
  EXPECT_EQ(plain.at("blocks.1.attn.qkv.weight").sizes(), (std::vector<int64_t>{96, 32}));
  EXPECT_FALSE(plain.count("register_tokens"));
}

TEST(TorchCheckpoint, LoadsPythonStateDictWithRegisters) {
  MLG_REQUIRE_PYTHON_TORCH();
  const TensorMap reg = load_torch_checkpoint(test::python_checkpoints().dir + "/reg4.pth");
  expect_matches_python("reg4", reg);
  EXPECT_EQ(reg.at("register_tokens").sizes(), (std::vector<int64_t>{1, 4, 32}));
}

TEST(TorchCheckpoint, LoadsPythonBlockChunks) {
  MLG_REQUIRE_PYTHON_TORCH();
  const TensorMap chunked = load_torch_checkpoint(test::python_checkpoints().dir + "/chunked.pth");
  expect_matches_python("chunked", chunked);
  EXPECT_TRUE(chunked.count("blocks.0.0.attn.qkv.weight"));
  EXPECT_TRUE(chunked.count("blocks.1.1.attn.qkv.weight"));
}

TEST(TorchCheckpoint, UnwrapsNestedModelDict) {
  MLG_REQUIRE_PYTHON_TORCH();
  const TensorMap nested = load_torch_checkpoint(test::python_checkpoints().dir + "/nested.pth");
  expect_matches_python("nested", nested);  // only the "model" entry; epoch/args are ignored
}

TEST(TorchCheckpoint, LoadsViewsDtypesAndFlattensDicts) {
  MLG_REQUIRE_PYTHON_TORCH();
  const TensorMap misc = load_torch_checkpoint(test::python_checkpoints().dir + "/misc.pth");
  expect_matches_python("misc", misc);  // includes "sub.a"; the tensor-free "meta" dict adds nothing
  const torch::Tensor view = misc.at("view");
  EXPECT_TRUE(torch::equal(view, torch::arange(24, torch::kFloat).reshape({4, 6}).slice(0, 1, 3).slice(1, 2, 5)));
  EXPECT_EQ(misc.at("half").scalar_type(), torch::kHalf);
  EXPECT_EQ(misc.at("bf16").scalar_type(), torch::kBFloat16);
  EXPECT_EQ(misc.at("flags").scalar_type(), torch::kBool);
  EXPECT_EQ(misc.at("scalar").dim(), 0);
  EXPECT_FLOAT_EQ(misc.at("scalar").item<float>(), 2.5f);
  EXPECT_EQ(misc.at("empty").sizes(), (std::vector<int64_t>{0, 3}));
}

TEST(TorchCheckpoint, TensorsOwnTheirMemory) {
  MLG_REQUIRE_PYTHON_TORCH();
  TensorMap misc = load_torch_checkpoint(test::python_checkpoints().dir + "/misc.pth");
  const torch::Tensor view_before = misc.at("view").clone();
  misc.at("base").fill_(-1.0f);  // a view loaded from the same storage must not change
  EXPECT_TRUE(torch::equal(misc.at("view"), view_before));
}

TEST(TorchCheckpoint, TruncatedPythonCheckpointThrows) {
  MLG_REQUIRE_PYTHON_TORCH();
  const std::string bytes = test::read_file(test::python_checkpoints().dir + "/plain.pth");
  const std::string path = write_zip_file("truncated.pth", bytes.substr(0, bytes.size() / 2));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"zip"});
}

// ---- crafted files: no Python needed

TEST(TorchCheckpoint, CraftedTensorLoads) {
  const std::string path =
      write_zip_file("crafted.pth", tensor_zip("FloatStorage", 6, 1, {2, 2}, {1, 2}, floats({0, 1, 2, 3, 4, 5})));
  const TensorMap m = load_torch_checkpoint(path);
  ASSERT_EQ(m.size(), 1u);
  // offset 1, strides (1, 2): [[1, 3], [2, 4]]
  EXPECT_TRUE(torch::equal(m.at("t"), torch::tensor({1.f, 3.f, 2.f, 4.f}).reshape({2, 2})));
}

TEST(TorchCheckpoint, Zip64DirectoryIsRead) {
  PickleBuilder p;
  p.op("}").op("(").str("t").tensor("FloatStorage", "0", 3, 0, {3}, {1}).op("u");
  const std::string path = write_zip_file(
      "zip64.pth", make_zip({{"a/data.pkl", p.done()}, {"a/data/0", floats({7, 8, 9})}}, 0, /*zip64=*/true));
  EXPECT_TRUE(torch::equal(load_torch_checkpoint(path).at("t"), torch::tensor({7.f, 8.f, 9.f})));
}

TEST(TorchCheckpoint, BigEndianStorageIsSwapped) {
  PickleBuilder p;
  p.op("}").op("(").str("t").tensor("IntStorage", "0", 2, 0, {2}, {1}).op("u");
  const std::string data = std::string("\x00\x00\x00\x01\x00\x00\x01\x00", 8);
  const std::string path = write_zip_file(
      "bigendian.pth", make_zip({{"a/data.pkl", p.done()}, {"a/byteorder", "big"}, {"a/data/0", data}}));
  const TensorMap m = load_torch_checkpoint(path);
  EXPECT_EQ(m.at("t")[0].item<int>(), 1);
  EXPECT_EQ(m.at("t")[1].item<int>(), 256);
}

TEST(TorchCheckpoint, TruncatedZipThrows) {
  const std::string zip = tensor_zip("FloatStorage", 4, 0, {4}, {1}, floats({1, 2, 3, 4}));
  for (size_t cut : {size_t(10), zip.size() / 2, zip.size() - 5}) {
    const std::string path = write_zip_file("cut.pth", zip.substr(0, cut));
    expect_error([&] { load_torch_checkpoint(path); }, path, {"zip"});
  }
}

TEST(TorchCheckpoint, CorruptCentralDirectoryThrows) {
  std::string zip = tensor_zip("FloatStorage", 4, 0, {4}, {1}, floats({1, 2, 3, 4}));
  const size_t cd = zip.find("PK\x01\x02");
  ASSERT_NE(cd, std::string::npos);
  zip[cd + 2] = 'X';
  const std::string path = write_zip_file("corrupt_cd.pth", zip);
  expect_error([&] { load_torch_checkpoint(path); }, path, {"central directory"});
}

TEST(TorchCheckpoint, EntryOffsetBeyondFileThrows) {
  std::string zip = tensor_zip("FloatStorage", 4, 0, {4}, {1}, floats({1, 2, 3, 4}));
  const size_t cd = zip.find("PK\x01\x02");
  zip.replace(cd + 42, 4, test::le_bytes(0x7FFFFFF0, 4));  // local header offset of the first entry
  const std::string path = write_zip_file("bad_offset.pth", zip);
  expect_error([&] { load_torch_checkpoint(path); }, path, {"beyond the end"});
}

TEST(TorchCheckpoint, CompressedEntryThrows) {
  PickleBuilder p;
  p.op("}");
  const std::string path = write_zip_file("deflated.pth", make_zip({{"a/data.pkl", p.done()}}, /*method=*/8));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"compressed", "a/data.pkl"});
}

TEST(TorchCheckpoint, NotAZipThrows) {
  const std::string path = write_zip_file("notzip.pth", std::string(100, 'x'));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"not a zip"});
}

TEST(TorchCheckpoint, ZipWithoutDataPklThrows) {
  const std::string path = write_zip_file("nodata.pth", make_zip({{"a/other", "x"}}));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"data.pkl"});
}

TEST(TorchCheckpoint, ForbiddenGlobalThrows) {
  PickleBuilder p;
  p.global("os", "system").str("echo pwned").op("\x85").op("R");
  const std::string path = write_zip_file("evil.pth", make_zip({{"a/data.pkl", p.done()}}));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"forbidden GLOBAL os.system"});
}

TEST(TorchCheckpoint, ForbiddenStackGlobalThrows) {
  PickleBuilder p;
  p.str("builtins").str("eval").op("\x93");
  const std::string path = write_zip_file("evil2.pth", make_zip({{"a/data.pkl", p.done()}}));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"builtins.eval"});
}

TEST(TorchCheckpoint, StorageLargerThanEntryThrows) {
  const std::string path =
      write_zip_file("short_storage.pth", tensor_zip("FloatStorage", 1000000, 0, {1000000}, {1}, floats({1, 2})));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"storage \"0\"", "1000000"});
}

TEST(TorchCheckpoint, ViewOutsideStorageThrows) {
  const std::string path =
      write_zip_file("outside.pth", tensor_zip("FloatStorage", 4, 2, {3}, {1}, floats({1, 2, 3, 4})));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"storage \"0\"", "reaches element 4"});
}

TEST(TorchCheckpoint, ZeroStrideExpansionIsBounded) {
  // One stored float expanded to 2^40 elements would be a 4 TB copy.
  const std::string path =
      write_zip_file("expand.pth", tensor_zip("FloatStorage", 1, 0, {int64_t(1) << 40}, {0}, floats({1})));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"copy more than"});
}

TEST(TorchCheckpoint, OverflowingShapeThrows) {
  const int64_t huge = int64_t(1) << 40;
  const std::string path =
      write_zip_file("overflow.pth", tensor_zip("FloatStorage", 4, 0, {huge, huge}, {1, 1}, floats({1, 2, 3, 4})));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"overflow"});
}

TEST(TorchCheckpoint, MissingStorageEntryThrows) {
  PickleBuilder p;
  p.op("}").op("(").str("t").tensor("FloatStorage", "7", 1, 0, {1}, {1}).op("u");
  const std::string path = write_zip_file("nostorage.pth", make_zip({{"a/data.pkl", p.done()}}));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"storage \"7\"", "a/data/7"});
}

TEST(TorchCheckpoint, UnknownStorageClassThrows) {
  PickleBuilder p;
  p.op("}").op("(").str("t").tensor("QInt8Storage", "0", 1, 0, {1}, {1}).op("u");
  const std::string path = write_zip_file("qint.pth", make_zip({{"a/data.pkl", p.done()}, {"a/data/0", "x"}}));
  expect_error([&] { load_torch_checkpoint(path); }, path, {"torch.QInt8Storage"});
}

TEST(TorchCheckpoint, MutatedFilesNeverCrash) {
  // Random byte flips of a valid two-tensor checkpoint: every outcome must be a result or a std::exception.
  PickleBuilder p;
  p.op("}").op("(").str("a").tensor("FloatStorage", "0", 6, 0, {2, 3}, {3, 1});
  p.str("b").tensor("HalfStorage", "1", 4, 1, {3}, {1}).op("u");
  const std::string zip = make_zip({{"archive/data.pkl", p.done()},
                                    {"archive/data/0", floats({1, 2, 3, 4, 5, 6})},
                                    {"archive/data/1", std::string(8, '\x3c')}});
  ASSERT_EQ(load_torch_checkpoint(write_zip_file("fuzz_base.pth", zip)).size(), 2u);
  std::mt19937 rng(42);
  const std::string path = temp_path("fuzz.pth");
  int failures = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::string bytes = zip;
    const int flips = 1 + int(rng() % 4);
    for (int f = 0; f < flips; ++f) bytes[rng() % bytes.size()] = char(rng());
    write_file(path, bytes);
    failures += !test::error_of([&] { load_torch_checkpoint(path); }).empty();
  }
  EXPECT_GT(failures, 0);
}

// ---- the pickle machine on its own

TensorMap unpickle(const std::string& program) {
  const StorageLoader no_storage = [](const std::string& key, torch::ScalarType, uint64_t) -> torch::Tensor {
    throw std::runtime_error("unexpected storage " + key);
  };
  return unpickle_tensors(program, no_storage, "test.pkl");
}

TEST(PickleReader, MalformedProgramsThrow) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"\x80\x02R.", "stack underflow"},
      {"\x80\x02h\x05.", "memo index 5"},
      {"\x80\x02X\xff\xff\xff\x7f", "runs past the end"},
      {"\x80\x02}", "truncated"},
      {"\x80\x02}}.", "STOP with 2"},
      {"\x80\x02K\x05.", "not a dict"},
      {"\x80\x02\xfe.", "unsupported opcode 0xfe"},
      {"\x80\x02}K\x01s.", "stack underflow"},
      {"\x80\x02K\x01(K\x02u.", "SETITEM on a int"},
      {"\x80\x02)K\x01" "a.", "APPEND to a tuple"},
      {"\x80\x02t.", "no MARK"},
      {"\x80\x02K\x01K\x02R.", "cannot call a int"},
  };
  for (const auto& [program, fragment] : cases)
    expect_error([&] { unpickle(program); }, "test.pkl", {fragment});
}

TEST(PickleReader, DeepNestingDoesNotOverflowTheStack) {
  // A 500000-deep list nest hangs off a dict; destroying it must not recurse.
  const size_t depth = 500000;
  PickleBuilder p;
  p.op("}").str("k").op(std::string(depth, ']') + std::string(depth - 1, 'a') + "s");
  EXPECT_TRUE(unpickle(p.done()).empty());
}

TEST(PickleReader, SelfReferenceIsHarmless) {
  // l = []; l.append(l); {"k": l}
  PickleBuilder p;
  p.op("}").str("k").op("]").op(std::string("q\x00h\x00", 4)).op("as");
  EXPECT_TRUE(unpickle(p.done()).empty());
}

TEST(PickleReader, StackIsBounded) {
  PickleLimits limits;
  limits.max_stack = 1000;
  const std::string p = "\x80\x02" + std::string(2000, 'N') + ".";
  const StorageLoader none = [](const std::string&, torch::ScalarType, uint64_t) { return torch::Tensor(); };
  expect_error([&] { unpickle_tensors(p, none, "test.pkl", limits); }, "test.pkl", {"stack deeper than 1000"});
}

TEST(PickleReader, OrderedDictWithPairsAndBigInts) {
  // OrderedDict([("a", 2**70)]) holds no tensor: empty result, no error.
  PickleBuilder p;
  p.global("collections", "OrderedDict").op("]").op("(").str("a").op(std::string("\x8a\x09", 2));
  p.op(std::string("\x00\x00\x00\x00\x00\x00\x00\x00\x40", 9)).op("\x86").op("e").op("\x85").op("R");
  EXPECT_TRUE(unpickle(p.done()).empty());
}

}  // namespace
}  // namespace mlg_stereo
