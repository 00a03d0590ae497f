#include "mlg_stereo/io/pfm.hpp"

#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace mlg_stereo {
namespace {

bool host_is_little_endian() {
  const std::uint32_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

void swap_bytes_4(unsigned char* p) {
  std::swap(p[0], p[3]);
  std::swap(p[1], p[2]);
}

std::vector<char> read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open PFM file: " + path);
  return std::vector<char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A cursor over the header bytes; every failure names the file and what was expected.
class HeaderParser {
 public:
  HeaderParser(const std::vector<char>& bytes, const std::string& path) : bytes_(bytes), path_(path) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("malformed PFM file " + path_ + ": " + what);
  }
  bool at_space() const { return pos_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos_])); }
  void skip_space() {
    while (at_space()) ++pos_;
  }
  std::string token(const char* what) {
    skip_space();
    std::string tok;
    while (pos_ < bytes_.size() && !at_space() && tok.size() < 64) tok += bytes_[pos_++];
    if (tok.empty()) fail(std::string("missing ") + what);
    if (!at_space()) fail(std::string("no whitespace after ") + what);
    return tok;
  }
  // The header ends with exactly one whitespace byte; the float data follow immediately.
  std::size_t data_offset() const { return pos_ + 1; }
  std::size_t magic() {
    if (bytes_.size() < 2 || bytes_[0] != 'P' || (bytes_[1] != 'f' && bytes_[1] != 'F')) {
      fail("magic is not \"Pf\" or \"PF\"");
    }
    pos_ = 2;
    if (!at_space()) fail("no whitespace after the magic");
    return bytes_[1] == 'F' ? 3 : 1;
  }

 private:
  const std::vector<char>& bytes_;
  const std::string& path_;
  std::size_t pos_ = 0;
};

int parse_dimension(HeaderParser& p, const char* what) {
  const std::string tok = p.token(what);
  std::size_t used = 0;
  long value = 0;
  try {
    value = std::stol(tok, &used);
  } catch (const std::exception&) {
    p.fail(std::string(what) + " is not an integer: '" + tok + "'");
  }
  if (used != tok.size() || value <= 0 || value > (1 << 20)) {
    p.fail(std::string(what) + " must be a positive integer, got '" + tok + "'");
  }
  return static_cast<int>(value);
}

double parse_scale(HeaderParser& p) {
  const std::string tok = p.token("scale");
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(tok, &used);
  } catch (const std::exception&) {
    p.fail("scale is not a number: '" + tok + "'");
  }
  if (used != tok.size() || value == 0.0 || !std::isfinite(value)) {
    p.fail("scale must be a finite non-zero number, got '" + tok + "'");
  }
  return value;
}

}  // namespace

cv::Mat read_pfm(const std::string& path) {
  const std::vector<char> bytes = read_all(path);
  HeaderParser parser(bytes, path);
  const std::size_t channels = parser.magic();
  const int width = parse_dimension(parser, "width");
  const int height = parse_dimension(parser, "height");
  const bool file_little = parse_scale(parser) < 0;
  const std::size_t offset = parser.data_offset();
  const std::size_t row_bytes = static_cast<std::size_t>(width) * channels * 4;
  const std::size_t expected = row_bytes * static_cast<std::size_t>(height);
  if (bytes.size() - offset != expected) {
    std::ostringstream msg;
    msg << "data block is " << (bytes.size() - offset) << " bytes, expected " << expected << " for " << width
        << "x" << height << "x" << channels << " float32";
    parser.fail(msg.str());
  }
  cv::Mat image(height, width, channels == 3 ? CV_32FC3 : CV_32FC1);
  const bool swap = file_little != host_is_little_endian();
  for (int r = 0; r < height; ++r) {
    // File rows run bottom to top.
    const char* src = bytes.data() + offset + static_cast<std::size_t>(height - 1 - r) * row_bytes;
    auto* dst = image.ptr<unsigned char>(r);
    std::memcpy(dst, src, row_bytes);
    if (swap) {
      for (std::size_t i = 0; i < row_bytes; i += 4) swap_bytes_4(dst + i);
    }
  }
  return image;
}

void write_pfm(const std::string& path, const cv::Mat& image, bool big_endian) {
  if (image.type() != CV_32FC1 && image.type() != CV_32FC3) {
    throw std::invalid_argument("write_pfm: image must be CV_32FC1 or CV_32FC3 (" + path + ")");
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot open PFM file for writing: " + path);
  out << (image.channels() == 3 ? "PF" : "Pf") << '\n'
      << image.cols << ' ' << image.rows << '\n'
      << (big_endian ? "1.0" : "-1.0") << '\n';
  const bool swap = big_endian == host_is_little_endian();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> row(static_cast<std::size_t>(image.cols) * image.channels());
  for (int r = image.rows - 1; r >= 0; --r) {
    const float* src = image.ptr<float>(r);
    for (std::size_t i = 0; i < row.size(); ++i) row[i] = std::isnan(src[i]) ? inf : src[i];
    if (swap) {
      for (float& v : row) swap_bytes_4(reinterpret_cast<unsigned char*>(&v));
    }
    out.write(reinterpret_cast<const char*>(row.data()), static_cast<std::streamsize>(row.size() * sizeof(float)));
  }
  if (!out.flush()) throw std::runtime_error("cannot write PFM file: " + path);
}

}  // namespace mlg_stereo
