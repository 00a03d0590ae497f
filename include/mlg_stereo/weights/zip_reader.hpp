// A minimal reader for uncompressed ("stored") zip archives such as torch.save files. It parses the central
// directory (zip64 included), never trusts a size or offset without checking it against the file, and
// refuses compressed or encrypted entries instead of inflating them.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace mlg_stereo {

namespace detail {
class InputFile;
}

class ZipReader {
 public:
  struct Entry {
    std::string name;
    uint64_t size = 0;             // uncompressed bytes
    uint64_t compressed_size = 0;
    uint64_t local_header_offset = 0;
    uint16_t method = 0;           // 0 = stored
    uint16_t flags = 0;
  };

  // Throws std::runtime_error starting with the path when the file is not a well-formed zip archive.
  explicit ZipReader(const std::string& path);
  ~ZipReader();
  ZipReader(const ZipReader&) = delete;
  ZipReader& operator=(const ZipReader&) = delete;

  const std::string& path() const { return path_; }
  uint64_t file_size() const;
  const std::vector<Entry>& entries() const { return entries_; }
  const Entry* find(const std::string& name) const;  // nullptr when absent

  // Reads the first n (<= entry.size) bytes of the entry into dst. Throws for compressed or encrypted
  // entries and for data that would run past the end of the file.
  void read(const Entry& entry, void* dst, uint64_t n);
  // The whole entry as a string; throws when it is larger than max_bytes.
  std::string read_string(const Entry& entry, uint64_t max_bytes);

 private:
  std::string path_;
  std::unique_ptr<detail::InputFile> file_;
  std::vector<Entry> entries_;
  std::map<std::string, size_t> by_name_;

  void read_directory();
  uint64_t data_offset(const Entry& entry);
};

}  // namespace mlg_stereo
