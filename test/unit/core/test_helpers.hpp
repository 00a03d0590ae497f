// Shared helpers of the core tests: scratch folders and synthetic stereo pairs.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <unistd.h>

namespace mlg_stereo {
namespace test {

// A fresh folder per test (pid + test name), removed at the end; several builds share /tmp.
class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("mlg_stereo_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Random texture pair with constant disparity d: left(x) = right(x - d). type CV_8UC1 or CV_8UC3.
inline void make_shifted_pair(int width, int height, int d, int type, cv::Mat& left, cv::Mat& right,
                              unsigned seed = 7) {
  cv::Mat texture(height, width + d, type);
  cv::RNG rng(seed);
  rng.fill(texture, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(256));
  left = texture(cv::Rect(0, 0, width, height)).clone();
  right = texture(cv::Rect(d, 0, width, height)).clone();
}

inline std::string shared_data(const std::string& relative) {
  return std::string(MLG_SHARED_DIR) + "/data/" + relative;
}

}  // namespace test
}  // namespace mlg_stereo
