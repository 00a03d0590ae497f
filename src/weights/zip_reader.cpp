#include "mlg_stereo/weights/zip_reader.hpp"

#include <algorithm>

#include "detail.hpp"

namespace mlg_stereo {
namespace {

constexpr uint32_t kLocalHeaderSig = 0x04034b50;
constexpr uint32_t kCentralHeaderSig = 0x02014b50;
constexpr uint32_t kEocdSig = 0x06054b50;
constexpr uint32_t kZip64EocdSig = 0x06064b50;
constexpr uint32_t kZip64LocatorSig = 0x07064b50;
constexpr uint64_t kEocdSize = 22;
constexpr uint64_t kCentralHeaderSize = 46;
constexpr uint64_t kLocalHeaderSize = 30;
constexpr uint64_t kMaxDirectoryBytes = uint64_t(256) << 20;

uint64_t le(const std::string& s, size_t at, int bytes) {
  return detail::load_le(reinterpret_cast<const unsigned char*>(s.data()) + at, bytes);
}

struct Directory {
  uint64_t offset, size, count;
};

}  // namespace

ZipReader::ZipReader(const std::string& path) : path_(path), file_(std::make_unique<detail::InputFile>(path)) {
  read_directory();
}

ZipReader::~ZipReader() = default;

uint64_t ZipReader::file_size() const { return file_->size(); }

const ZipReader::Entry* ZipReader::find(const std::string& name) const {
  auto it = by_name_.find(name);
  return it == by_name_.end() ? nullptr : &entries_[it->second];
}

void ZipReader::read_directory() {
  const uint64_t size = file_->size();
  if (size < kEocdSize) throw std::runtime_error(path_ + ": not a zip archive (file of " + std::to_string(size) + " bytes)");
  // The end-of-central-directory record sits in the last 22 + (up to 65535 comment) bytes.
  const uint64_t tail_len = std::min<uint64_t>(size, kEocdSize + 0xFFFF);
  const std::string tail = file_->read_string(size - tail_len, tail_len, "zip trailer");
  int64_t eocd = -1;
  for (int64_t i = static_cast<int64_t>(tail_len - kEocdSize); i >= 0; --i)
    if (le(tail, size_t(i), 4) == kEocdSig) { eocd = i; break; }
  if (eocd < 0) throw std::runtime_error(path_ + ": not a zip archive (no end-of-central-directory record; truncated?)");
  const size_t e = static_cast<size_t>(eocd);
  Directory dir{le(tail, e + 16, 4), le(tail, e + 12, 4), le(tail, e + 10, 2)};
  const uint64_t eocd_pos = size - tail_len + uint64_t(eocd);

  if (dir.offset == 0xFFFFFFFF || dir.size == 0xFFFFFFFF || dir.count == 0xFFFF) {
    // Zip64: a locator just before the classic record points at the 64-bit record.
    if (eocd_pos < 20) throw std::runtime_error(path_ + ": zip64 archive without a zip64 locator");
    const std::string loc = file_->read_string(eocd_pos - 20, 20, "zip64 locator");
    if (le(loc, 0, 4) != kZip64LocatorSig) throw std::runtime_error(path_ + ": zip64 archive without a zip64 locator");
    const std::string rec = file_->read_string(le(loc, 8, 8), 56, "zip64 end-of-central-directory record");
    if (le(rec, 0, 4) != kZip64EocdSig) throw std::runtime_error(path_ + ": bad zip64 end-of-central-directory record");
    dir = Directory{le(rec, 48, 8), le(rec, 40, 8), le(rec, 32, 8)};
  }
  const auto dir_end = detail::checked_add(dir.offset, dir.size);
  if (!dir_end || *dir_end > eocd_pos || dir.size > kMaxDirectoryBytes)
    throw std::runtime_error(path_ + ": zip central directory [" + std::to_string(dir.offset) + ", +" +
                             std::to_string(dir.size) + ") lies outside the file (truncated?)");
  if (dir.count > dir.size / kCentralHeaderSize)
    throw std::runtime_error(path_ + ": zip central directory claims " + std::to_string(dir.count) +
                             " entries but has room for " + std::to_string(dir.size / kCentralHeaderSize));
  const std::string cd = file_->read_string(dir.offset, dir.size, "zip central directory");

  size_t at = 0;
  for (uint64_t n = 0; n < dir.count; ++n) {
    if (cd.size() - at < kCentralHeaderSize || le(cd, at, 4) != kCentralHeaderSig)
      throw std::runtime_error(path_ + ": corrupt zip central directory at entry " + std::to_string(n));
    Entry entry;
    entry.flags = static_cast<uint16_t>(le(cd, at + 8, 2));
    entry.method = static_cast<uint16_t>(le(cd, at + 10, 2));
    entry.compressed_size = le(cd, at + 20, 4);
    entry.size = le(cd, at + 24, 4);
    const size_t name_len = le(cd, at + 28, 2), extra_len = le(cd, at + 30, 2), comment_len = le(cd, at + 32, 2);
    entry.local_header_offset = le(cd, at + 42, 4);
    const size_t record = kCentralHeaderSize + name_len + extra_len + comment_len;
    if (cd.size() - at < record)
      throw std::runtime_error(path_ + ": corrupt zip central directory at entry " + std::to_string(n));
    entry.name = cd.substr(at + kCentralHeaderSize, name_len);

    // Zip64 extra field: 64-bit values, in this order, for exactly the fields saturated above.
    size_t x = at + kCentralHeaderSize + name_len;
    const size_t x_end = x + extra_len;
    while (x + 4 <= x_end) {
      const uint64_t id = le(cd, x, 2), len = le(cd, x + 2, 2);
      if (x + 4 + len > x_end) break;
      if (id == 1) {
        size_t f = x + 4;
        const auto take = [&](uint64_t& field) {
          if (field != 0xFFFFFFFF) return;
          if (f + 8 > x + 4 + len) throw std::runtime_error(path_ + ": bad zip64 field for \"" + entry.name + "\"");
          field = le(cd, f, 8);
          f += 8;
        };
        take(entry.size);
        take(entry.compressed_size);
        take(entry.local_header_offset);
      }
      x += 4 + len;
    }
    if (by_name_.count(entry.name)) throw std::runtime_error(path_ + ": duplicate zip entry \"" + entry.name + "\"");
    by_name_[entry.name] = entries_.size();
    entries_.push_back(std::move(entry));
    at += record;
  }
}

uint64_t ZipReader::data_offset(const Entry& entry) {
  const std::string where = path_ + ": zip entry \"" + entry.name + "\"";
  if (entry.method != 0)
    throw std::runtime_error(where + " is compressed (method " + std::to_string(entry.method) +
                             "); only stored entries are supported");
  if (entry.flags & 1) throw std::runtime_error(where + " is encrypted");
  if (entry.compressed_size != entry.size)
    throw std::runtime_error(where + " is stored but its compressed and uncompressed sizes differ");
  char header[kLocalHeaderSize];
  file_->read(entry.local_header_offset, header, kLocalHeaderSize, "local header of \"" + entry.name + "\"");
  const std::string h(header, kLocalHeaderSize);
  if (le(h, 0, 4) != kLocalHeaderSig) throw std::runtime_error(where + ": bad local header signature");
  const uint64_t start = entry.local_header_offset + kLocalHeaderSize + le(h, 26, 2) + le(h, 28, 2);
  const auto end = detail::checked_add(start, entry.size);
  if (!end || *end > file_->size())
    throw std::runtime_error(where + " (" + std::to_string(entry.size) + " bytes at offset " + std::to_string(start) +
                             ") runs past the end of the " + std::to_string(file_->size()) + "-byte file (truncated?)");
  return start;
}

void ZipReader::read(const Entry& entry, void* dst, uint64_t n) {
  if (n > entry.size) throw std::runtime_error(path_ + ": zip entry \"" + entry.name + "\" is shorter than expected");
  file_->read(data_offset(entry), dst, n, "zip entry \"" + entry.name + "\"");
}

std::string ZipReader::read_string(const Entry& entry, uint64_t max_bytes) {
  if (entry.size > max_bytes)
    throw std::runtime_error(path_ + ": zip entry \"" + entry.name + "\" has " + std::to_string(entry.size) +
                             " bytes, more than the limit of " + std::to_string(max_bytes));
  const uint64_t start = data_offset(entry);
  return file_->read_string(start, entry.size, "zip entry \"" + entry.name + "\"");
}

}  // namespace mlg_stereo
