// Internal helpers shared by the weight readers: overflow-checked size arithmetic, formatting, file access.
#pragma once

#include <cstdint>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace mlg_stereo::detail {

// nullopt on overflow of uint64 (sizes from hostile files are multiplied before any allocation).
inline std::optional<uint64_t> checked_mul(uint64_t a, uint64_t b) {
  uint64_t r = 0;
  if (__builtin_mul_overflow(a, b, &r)) return std::nullopt;
  return r;
}
inline std::optional<uint64_t> checked_add(uint64_t a, uint64_t b) {
  uint64_t r = 0;
  if (__builtin_add_overflow(a, b, &r)) return std::nullopt;
  return r;
}

// Product of dims (all >= 0) or nullopt when it overflows; limit bounds it further.
inline std::optional<uint64_t> checked_numel(const std::vector<int64_t>& shape, uint64_t limit = UINT64_MAX) {
  uint64_t n = 1;
  for (const int64_t d : shape) {
    if (d < 0) return std::nullopt;
    const auto m = checked_mul(n, static_cast<uint64_t>(d));
    if (!m || *m > limit) return std::nullopt;
    n = *m;
  }
  return n;
}

inline std::string shape_string(c10::IntArrayRef shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}
inline std::string shape_string(const std::vector<int64_t>& shape) { return shape_string(c10::IntArrayRef(shape)); }

// A read-only file with bounds-checked positioned reads.
class InputFile {
 public:
  explicit InputFile(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw std::runtime_error(path + ": cannot open file");
    in_.seekg(0, std::ios::end);
    const std::streamoff end = in_.tellg();
    if (end < 0) throw std::runtime_error(path + ": cannot determine the file size");
    size_ = static_cast<uint64_t>(end);
  }
  const std::string& path() const { return path_; }
  uint64_t size() const { return size_; }

  // Reads exactly n bytes at offset; what names the item for the error message.
  void read(uint64_t offset, void* dst, uint64_t n, const std::string& what) {
    check_range(offset, n, what);
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    if (n > 0 && !in_.read(static_cast<char*>(dst), static_cast<std::streamsize>(n)))
      throw std::runtime_error(path_ + ": read error in " + what);
  }
  // Checked before allocating, so a hostile length never turns into a huge buffer.
  std::string read_string(uint64_t offset, uint64_t n, const std::string& what) {
    check_range(offset, n, what);
    std::string s(static_cast<size_t>(n), '\0');
    read(offset, s.data(), n, what);
    return s;
  }

 private:
  void check_range(uint64_t offset, uint64_t n, const std::string& what) const {
    const auto end = checked_add(offset, n);
    if (!end || *end > size_)
      throw std::runtime_error(path_ + ": " + what + " at bytes [" + std::to_string(offset) + ", " +
                               (end ? std::to_string(*end) : std::string("overflow")) + ") lies beyond the end of the " +
                               std::to_string(size_) + "-byte file");
  }

  std::string path_;
  std::ifstream in_;
  uint64_t size_ = 0;
};

inline uint64_t load_le(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace mlg_stereo::detail
