// Writing a file so that a crash or a full disk never leaves a half-written one under the final name:
// the bytes go to PATH.partial, are flushed to the disk (fsync), and only then renamed over PATH.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace mlg_stereo {

struct ByteSpan {
  const void* data;
  size_t size;
};

// Writes the spans one after another. Throws std::runtime_error naming PATH (and errno's text) on failure;
// PATH.partial is removed then and PATH is left as it was.
void write_file_atomically(const std::string& path, const std::vector<ByteSpan>& spans);
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace mlg_stereo
