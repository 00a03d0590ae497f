// The main() of every gtest executable of cmake/tests.cmake: gtest's, plus a record of the cases that skipped
// and why. With MLG_GTEST_SKIP_REPORT=FILE set (ctest sets it), FILE is removed at the start and written at the
// end, one line per skipped case: "Suite.Case<TAB>reason". The ctest entry <test>_skips (cmake/report_gtest_skips
// .cmake) shows them as skipped and scripts/run_tests.sh lists them; the exit code stays gtest's, so a failure
// always fails the test's own ctest entry.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

class SkipRecorder : public ::testing::EmptyTestEventListener {
 public:
  explicit SkipRecorder(std::string path) : path_(std::move(path)) { std::remove(path_.c_str()); }

  void OnTestEnd(const ::testing::TestInfo& info) override {
    const ::testing::TestResult& result = *info.result();
    if (!result.Skipped()) return;
    std::string why;
    for (int i = 0; i < result.total_part_count(); ++i) {
      const auto& part = result.GetTestPartResult(i);
      if (!part.skipped() || part.message() == nullptr) continue;
      why += (why.empty() ? "" : " ") + std::string(part.message());
    }
    for (char& c : why) {
      if (c == '\n' || c == '\r' || c == '\t') c = ' ';
      if (c == ';') c = ',';  // CMake reads the file as a list
    }
    if (why.empty()) why = "(no reason given)";
    lines_.push_back(std::string(info.test_suite_name()) + "." + info.name() + "\t" + why);
  }

  void OnTestProgramEnd(const ::testing::UnitTest&) override {
    const std::string partial = path_ + ".partial";
    {
      std::ofstream out(partial, std::ios::trunc);
      for (const auto& line : lines_) out << line << '\n';
      if (!out) {
        std::fprintf(stderr, "gtest_main: cannot write the skip report %s\n", partial.c_str());
        return;
      }
    }
    if (std::rename(partial.c_str(), path_.c_str()) != 0) {
      std::fprintf(stderr, "gtest_main: cannot write the skip report %s\n", path_.c_str());
    }
  }

 private:
  std::string path_;
  std::vector<std::string> lines_;
};

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const char* report = std::getenv("MLG_GTEST_SKIP_REPORT");
  if (report != nullptr && *report != '\0') {
    ::testing::UnitTest::GetInstance()->listeners().Append(new SkipRecorder(report));
  }
  return RUN_ALL_TESTS();
}
