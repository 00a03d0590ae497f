#include "mlg_stereo/common/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace mlg_stereo {
namespace {

std::string errno_text() { return std::strerror(errno); }

void write_all(int fd, const ByteSpan& span) {
  const char* p = static_cast<const char*>(span.data);
  size_t left = span.size;
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error("write failed: " + errno_text());
    p += n;
    left -= static_cast<size_t>(n);
  }
}

// The rename itself is durable only once the folder's entry is on disk.
void sync_parent_folder(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const std::string folder = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;  // best effort: some file systems refuse to open folders
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

void write_file_atomically(const std::string& path, const std::vector<ByteSpan>& spans) {
  const std::string tmp = path + ".partial";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(path + ": cannot open " + tmp + " for writing: " + errno_text());
  try {
    for (const ByteSpan& span : spans) write_all(fd, span);
    if (::fsync(fd) != 0) throw std::runtime_error("fsync failed: " + errno_text());
  } catch (const std::exception& e) {
    ::close(fd);
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": " + e.what() + " (disk full?)");
  }
  if (::close(fd) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": closing " + tmp + " failed: " + errno_text());
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = errno_text();
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename " + tmp + " into place: " + reason);
  }
  sync_parent_folder(path);
}

void write_file_atomically(const std::string& path, const std::string& text) {
  write_file_atomically(path, {ByteSpan{text.data(), text.size()}});
}

}  // namespace mlg_stereo
