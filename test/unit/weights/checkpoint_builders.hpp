// What the weight tests add to ../test_support.hpp: crafted zip and pickle bytes, the Python-built checkpoints.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "../test_support.hpp"

namespace mlg_stereo::test {

inline std::string le_bytes(uint64_t v, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += char((v >> (8 * i)) & 0xFF);
  return s;
}

inline uint32_t crc32(const std::string& data) {
  uint32_t c = 0xFFFFFFFFu;
  for (const unsigned char b : data) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

// A stored (uncompressed) zip archive. method != 0 marks entries compressed. zip64 writes the central
// directory the way large (> 4 GB) torch.save files do: saturated 32-bit fields, 64-bit values in extras.
inline std::string make_zip(const std::vector<std::pair<std::string, std::string>>& entries, uint16_t method = 0,
                            bool zip64 = false) {
  std::string out, dir;
  for (const auto& [name, data] : entries) {
    const uint64_t offset = out.size();
    const std::string head = le_bytes(20, 2) + le_bytes(0, 2) + le_bytes(method, 2) + le_bytes(0, 4) + le_bytes(crc32(data), 4);
    const std::string sizes = le_bytes(data.size(), 4) + le_bytes(data.size(), 4);
    out += le_bytes(0x04034b50, 4) + head + sizes + le_bytes(name.size(), 2) + le_bytes(0, 2) + name + data;
    const std::string extra = zip64 ? le_bytes(1, 2) + le_bytes(24, 2) + le_bytes(data.size(), 8) +
                                          le_bytes(data.size(), 8) + le_bytes(offset, 8)
                                    : std::string();
    dir += le_bytes(0x02014b50, 4) + le_bytes(45, 2) + head + (zip64 ? le_bytes(0xFFFFFFFF, 4) + le_bytes(0xFFFFFFFF, 4) : sizes) +
           le_bytes(name.size(), 2) + le_bytes(extra.size(), 2) + le_bytes(0, 2) + le_bytes(0, 2) + le_bytes(0, 2) +
           le_bytes(0, 4) + le_bytes(zip64 ? 0xFFFFFFFF : offset, 4) + name + extra;
  }
  const uint64_t dir_offset = out.size();
  out += dir;
  if (zip64) {
    const uint64_t record = out.size();
    out += le_bytes(0x06064b50, 4) + le_bytes(44, 8) + le_bytes(45, 2) + le_bytes(45, 2) + le_bytes(0, 4) +
           le_bytes(0, 4) + le_bytes(entries.size(), 8) + le_bytes(entries.size(), 8) + le_bytes(dir.size(), 8) +
           le_bytes(dir_offset, 8);
    out += le_bytes(0x07064b50, 4) + le_bytes(0, 4) + le_bytes(record, 8) + le_bytes(1, 4);
    out += le_bytes(0x06054b50, 4) + le_bytes(0, 2) + le_bytes(0, 2) + le_bytes(0xFFFF, 2) + le_bytes(0xFFFF, 2) +
           le_bytes(0xFFFFFFFF, 4) + le_bytes(0xFFFFFFFF, 4) + le_bytes(0, 2);
    return out;
  }
  out += le_bytes(0x06054b50, 4) + le_bytes(0, 2) + le_bytes(0, 2) + le_bytes(entries.size(), 2) +
         le_bytes(entries.size(), 2) + le_bytes(dir.size(), 4) + le_bytes(dir_offset, 4) + le_bytes(0, 2);
  return out;
}

// Builds pickle programs opcode by opcode (protocol 2, as torch.save writes them).
struct PickleBuilder {
  std::string b = "\x80\x02";
  PickleBuilder& op(const std::string& raw) { b += raw; return *this; }
  PickleBuilder& str(const std::string& s) { b += "X" + le_bytes(s.size(), 4) + s; return *this; }
  PickleBuilder& integer(int64_t v) {
    if (v >= INT32_MIN && v <= INT32_MAX) b += "J" + le_bytes(uint64_t(v), 4);
    else b += std::string("\x8a\x08", 2) + le_bytes(uint64_t(v), 8);
    return *this;
  }
  PickleBuilder& global(const std::string& module, const std::string& name) {
    b += "c" + module + "\n" + name + "\n";
    return *this;
  }
  PickleBuilder& ints(const std::vector<int64_t>& v) {
    op("(");
    for (int64_t x : v) integer(x);
    return op("t");
  }
  // _rebuild_tensor_v2(('storage', torch.<cls>, key, 'cpu', numel), offset, size, stride, False, OrderedDict())
  PickleBuilder& tensor(const std::string& cls, const std::string& key, int64_t numel, int64_t offset,
                        const std::vector<int64_t>& size, const std::vector<int64_t>& stride) {
    global("torch._utils", "_rebuild_tensor_v2").op("(").op("(").str("storage").global("torch", cls).str(key).str("cpu");
    integer(numel).op("t").op("Q").integer(offset).ints(size).ints(stride).op("\x89");
    return global("collections", "OrderedDict").op(")").op("R").op("t").op("R");
  }
  std::string done() { return b + "."; }
};

// One tensor "t" in a dict, as a complete torch.save-style zip with the given storage bytes.
inline std::string tensor_zip(const std::string& cls, int64_t numel, int64_t offset, const std::vector<int64_t>& size,
                              const std::vector<int64_t>& stride, const std::string& storage_bytes) {
  PickleBuilder p;
  p.op("}").op("(").str("t").tensor(cls, "0", numel, offset, size, stride).op("u");
  return make_zip({{"archive/data.pkl", p.done()}, {"archive/byteorder", "little"}, {"archive/data/0", storage_bytes}});
}

// Checkpoints written once per test run by Debian's python3-torch (see make_python_checkpoints.py below).
struct PythonCheckpoints {
  bool available = false;
  std::string why;  // when not available
  std::string dir;  // <dir>/<name>.pth and <dir>/<name>/<key>.bin raw tensor bytes, <dir>/<name>/index.txt
};

const PythonCheckpoints& python_checkpoints();

// The raw bytes that Python dumped for a key of a checkpoint, as a tensor of like's dtype and shape.
torch::Tensor python_tensor(const std::string& name, const std::string& key, const torch::Tensor& like);

// Requires the checkpoints, or skips the calling test.
#define MLG_REQUIRE_PYTHON_TORCH()                                                     \
  do {                                                                                 \
    if (!::mlg_stereo::test::python_checkpoints().available)                           \
      GTEST_SKIP() << ::mlg_stereo::test::python_checkpoints().why;                    \
  } while (0)

}  // namespace mlg_stereo::test
