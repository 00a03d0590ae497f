// Helpers every unit test area shares: scratch folders and files, error messages, ../shared/data.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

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
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// The temp_path() names of this process, removed when it ends, so that test runs leave nothing behind in the
// shared temporary folder.
inline std::vector<std::string>& temp_paths_to_remove() {
  struct Registry {
    std::vector<std::string> paths;
    ~Registry() {
      std::error_code ec;
      for (const auto& p : paths) std::filesystem::remove_all(p, ec);
    }
  };
  static Registry registry;
  return registry.paths;
}

// A file name in the temporary folder, unique to this process (removed at its end).
inline std::string temp_path(const std::string& name) {
  const std::string path = ::testing::TempDir() + "mlg_stereo_" + std::to_string(::getpid()) + "_" + name;
  temp_paths_to_remove().push_back(path);
  return path;
}

inline void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The message of the std::exception that fn throws, or "" when it throws nothing.
inline std::string error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// Expects fn to throw an error that starts with prefix and contains every fragment.
inline void expect_error(const std::function<void()>& fn, const std::string& prefix,
                         const std::vector<std::string>& fragments) {
  const std::string msg = error_of(fn);
  ASSERT_FALSE(msg.empty()) << "expected an exception";
  EXPECT_EQ(msg.rfind(prefix, 0), 0u) << "message does not start with " << prefix << ": " << msg;
  for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "missing \"" << f << "\" in: " << msg;
}

// ../shared/data/<relative> (absent on a fresh clone).
inline std::string shared_data(const std::string& relative) {
  return std::string(MLG_SHARED_DIR) + "/data/" + relative;
}

}  // namespace test
}  // namespace mlg_stereo

// Skips the calling test, saying what is missing, when ../shared/data/<relative> does not exist.
#define MLG_REQUIRE_SHARED(relative)                                                                      \
  do {                                                                                                    \
    if (!std::filesystem::exists(::mlg_stereo::test::shared_data(relative)))                              \
      GTEST_SKIP() << "../shared/data absent: " << ::mlg_stereo::test::shared_data(relative)              \
                   << " not found, test skipped";                                                         \
  } while (0)
