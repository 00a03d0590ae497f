// PFM against hand-written bytes: both byte orders, bottom-to-top rows, NaN written as inf, strict parsing.
#include <cmath>
#include <cstring>
#include <filesystem>

#include <gtest/gtest.h>

#include "mlg_stereo/io/pfm.hpp"
#include "synthetic_pairs.hpp"

namespace mlg_stereo {
namespace {

using test::ScratchDir;

std::string float_bytes(float v, bool big_endian) {
  unsigned char b[4];
  std::memcpy(b, &v, 4);  // the test host is little endian (x86-64, aarch64)
  if (big_endian) {
    std::swap(b[0], b[3]);
    std::swap(b[1], b[2]);
  }
  return std::string(reinterpret_cast<char*>(b), 4);
}

// A 2x2 image with top row (1, 2), bottom row (3, 4): the file stores the bottom row first.
std::string two_by_two(bool big_endian) {
  std::string s = big_endian ? "Pf\n2 2\n1.0\n" : "Pf\n2 2\n-1.0\n";
  for (float v : {3.f, 4.f, 1.f, 2.f}) s += float_bytes(v, big_endian);
  return s;
}

void expect_two_by_two(const cv::Mat& m) {
  ASSERT_EQ(m.type(), CV_32FC1);
  ASSERT_EQ(m.size(), cv::Size(2, 2));
  EXPECT_EQ(m.at<float>(0, 0), 1.f);
  EXPECT_EQ(m.at<float>(0, 1), 2.f);
  EXPECT_EQ(m.at<float>(1, 0), 3.f);
  EXPECT_EQ(m.at<float>(1, 1), 4.f);
}

cv::Mat reference() { return (cv::Mat_<float>(2, 2) << 1, 2, 3, 4); }

TEST(Pfm, ReadsLittleEndianBottomToTop) {
  ScratchDir dir;
  test::write_file(dir.file("le.pfm"), two_by_two(false));
  expect_two_by_two(read_pfm(dir.file("le.pfm")));
}

TEST(Pfm, ReadsBigEndian) {
  ScratchDir dir;
  test::write_file(dir.file("be.pfm"), two_by_two(true));
  expect_two_by_two(read_pfm(dir.file("be.pfm")));
}

TEST(Pfm, WritesExactBytesInBothOrders) {
  ScratchDir dir;
  write_pfm(dir.file("le.pfm"), reference());
  EXPECT_EQ(test::read_file(dir.file("le.pfm")), two_by_two(false));
  write_pfm(dir.file("be.pfm"), reference(), true);
  EXPECT_EQ(test::read_file(dir.file("be.pfm")), two_by_two(true));
  expect_two_by_two(read_pfm(dir.file("be.pfm")));
}

TEST(Pfm, NanIsWrittenAsInfinity) {
  ScratchDir dir;
  cv::Mat m = reference();
  m.at<float>(0, 1) = std::nanf("");
  m.at<float>(1, 0) = -INFINITY;
  write_pfm(dir.file("nan.pfm"), m);
  const cv::Mat back = read_pfm(dir.file("nan.pfm"));
  EXPECT_TRUE(std::isinf(back.at<float>(0, 1)) && back.at<float>(0, 1) > 0);
  EXPECT_TRUE(std::isinf(back.at<float>(1, 0)) && back.at<float>(1, 0) < 0);
  EXPECT_EQ(back.at<float>(1, 1), 4.f);
}

TEST(Pfm, ColourRoundTripKeepsChannelOrder) {
  ScratchDir dir;
  cv::Mat m(3, 5, CV_32FC3);
  cv::randu(m, cv::Scalar::all(-100), cv::Scalar::all(100));
  for (bool be : {false, true}) {
    write_pfm(dir.file("c.pfm"), m, be);
    const std::string bytes = test::read_file(dir.file("c.pfm"));
    EXPECT_EQ(bytes.substr(0, 3), "PF\n");
    const cv::Mat back = read_pfm(dir.file("c.pfm"));
    ASSERT_EQ(back.type(), CV_32FC3);
    EXPECT_EQ(cv::norm(back, m, cv::NORM_INF), 0.0);
  }
}

TEST(Pfm, HeaderWithExtraWhitespaceAndScaleMagnitude) {
  ScratchDir dir;
  std::string s = "Pf\n2   2\n-0.00390625\n";
  for (float v : {3.f, 4.f, 1.f, 2.f}) s += float_bytes(v, false);
  test::write_file(dir.file("ws.pfm"), s);
  expect_two_by_two(read_pfm(dir.file("ws.pfm")));
}

void expect_error(const std::string& path, const std::string& contents, const std::string& fragment) {
  test::write_file(path, contents);
  try {
    read_pfm(path);
    FAIL() << "accepted: " << fragment;
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  }
}

TEST(Pfm, StrictParsingNamesTheFile) {
  ScratchDir dir;
  const std::string good = two_by_two(false);
  expect_error(dir.file("magic.pfm"), "P6\n2 2\n255\n", "magic");
  expect_error(dir.file("short.pfm"), good.substr(0, good.size() - 1), "data block");
  expect_error(dir.file("long.pfm"), good + "x", "data block");
  expect_error(dir.file("zero.pfm"), "Pf\n2 2\n0\n" + good.substr(12), "scale");
  expect_error(dir.file("width.pfm"), "Pf\n-2 2\n-1\n", "width");
  expect_error(dir.file("height.pfm"), "Pf\n2 x\n-1\n", "height");
  expect_error(dir.file("empty.pfm"), "", "magic");
  try {
    read_pfm(dir.file("missing.pfm"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.pfm"), std::string::npos);
  }
}

TEST(Pfm, RejectsUnsupportedTypes) {
  ScratchDir dir;
  EXPECT_THROW(write_pfm(dir.file("x.pfm"), cv::Mat(2, 2, CV_8UC1)), std::invalid_argument);
  EXPECT_THROW(write_pfm(dir.path().string() + "/no/such/dir/x.pfm", reference()), std::runtime_error);
}

TEST(Pfm, ReadsSceneFlowSample) {
  const std::string folder = test::shared_data("sceneflow_sample/disparity/left");
  if (!std::filesystem::is_directory(folder)) GTEST_SKIP() << "../shared absent: " << folder;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    const cv::Mat d = read_pfm(entry.path().string());
    EXPECT_EQ(d.size(), cv::Size(960, 540));
    double lo = 0, hi = 0;
    cv::minMaxLoc(d, &lo, &hi);
    EXPECT_GT(hi, 1.0);  // Scene Flow disparities are positive, in pixels
    EXPECT_LT(hi, 960.0);
  }
}

}  // namespace
}  // namespace mlg_stereo
