// Image reading errors and conversions, KITTI disparity PNG, colour map and PLY.
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "mlg_stereo/io/colormap.hpp"
#include "mlg_stereo/io/disparity_png.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/ply.hpp"
#include "synthetic_pairs.hpp"

namespace mlg_stereo {
namespace {

using test::ScratchDir;

void expect_read_error(const std::string& path, const std::string& fragment) {
  try {
    read_image(path);
    FAIL() << "read " << path;
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  }
}

TEST(ImageIo, ErrorsNameTheFileAndTheCause) {
  ScratchDir dir;
  expect_read_error(dir.file("missing.png"), "not found");
  test::write_file(dir.file("empty.png"), "");
  expect_read_error(dir.file("empty.png"), "empty");
  test::write_file(dir.file("garbage.png"), "this is not a png");
  expect_read_error(dir.file("garbage.png"), "decode");
  expect_read_error(dir.path().string(), "not a regular file");
}

TEST(ImageIo, ReadKeepsSixteenBits) {
  ScratchDir dir;
  cv::Mat img(3, 4, CV_16UC1, cv::Scalar(4000));
  write_image(dir.file("a.png"), img);
  const cv::Mat back = read_image(dir.file("a.png"));
  EXPECT_EQ(back.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(back, img, cv::NORM_INF), 0.0);
}

TEST(ImageIo, ConversionsToEightBit) {
  const cv::Mat grey16(2, 2, CV_16UC1, cv::Scalar(65535));
  EXPECT_EQ(to_grey8(grey16).type(), CV_8UC1);
  EXPECT_EQ(to_grey8(grey16).at<uchar>(0, 0), 255);
  EXPECT_EQ(to_bgr8(grey16).type(), CV_8UC3);
  const cv::Mat bgra(2, 2, CV_8UC4, cv::Scalar(10, 20, 30, 255));
  EXPECT_EQ(to_bgr8(bgra).at<cv::Vec3b>(1, 1), cv::Vec3b(10, 20, 30));
  EXPECT_EQ(to_grey8(bgra).type(), CV_8UC1);
  const cv::Mat grey(2, 2, CV_8UC1, cv::Scalar(77));
  EXPECT_EQ(to_bgr8(grey).at<cv::Vec3b>(0, 1), cv::Vec3b(77, 77, 77));
  EXPECT_EQ(to_grey8(grey).data, grey.data);  // no copy when nothing changes
  try {
    to_grey8(cv::Mat(2, 2, CV_32FC1));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("32FC1"), std::string::npos) << e.what();
  }
}

TEST(DisparityPng, RoundTripWithinQuantisation) {
  ScratchDir dir;
  cv::Mat d = (cv::Mat_<float>(2, 4) << 12.34f, 0.f, std::nanf(""), -3.f, 255.99f, 300.f, 1.f / 256, INFINITY);
  write_disparity_png(dir.file("d.png"), d);
  const cv::Mat raw = cv::imread(dir.file("d.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 0), 3159);  // round(12.34 * 256)
  EXPECT_EQ(raw.at<std::uint16_t>(0, 1), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 2), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(0, 3), 0);
  EXPECT_EQ(raw.at<std::uint16_t>(1, 1), 65535);  // clamped
  EXPECT_EQ(raw.at<std::uint16_t>(1, 2), 1);
  EXPECT_EQ(raw.at<std::uint16_t>(1, 3), 0);
  const cv::Mat back = read_disparity_png(dir.file("d.png"));
  ASSERT_EQ(back.type(), CV_32FC1);
  EXPECT_NEAR(back.at<float>(0, 0), 12.34f, 0.5 / 256);
  EXPECT_TRUE(std::isnan(back.at<float>(0, 1)));
  EXPECT_TRUE(std::isnan(back.at<float>(0, 3)));
  EXPECT_NEAR(back.at<float>(1, 0), 255.99f, 0.5 / 256);
  EXPECT_FLOAT_EQ(back.at<float>(1, 2), 1.f / 256);
}

TEST(DisparityPng, RandomRoundTrip) {
  ScratchDir dir;
  cv::Mat d(40, 50, CV_32FC1);
  cv::randu(d, cv::Scalar(0.01), cv::Scalar(250));
  write_disparity_png(dir.file("r.png"), d);
  EXPECT_LE(cv::norm(read_disparity_png(dir.file("r.png")), d, cv::NORM_INF), 0.5 / 256 + 1e-6);
}

TEST(DisparityPng, ReaderRejectsEightBitAndNamesFile) {
  ScratchDir dir;
  write_image(dir.file("grey.png"), cv::Mat(2, 2, CV_8UC1, cv::Scalar(3)));
  try {
    read_disparity_png(dir.file("grey.png"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(dir.file("grey.png")), std::string::npos);
  }
}

TEST(Colormap, InvalidIsBlackAndRangeIsRobust) {
  cv::Mat d(10, 10, CV_32FC1);
  for (int i = 0; i < 100; ++i) d.at<float>(i / 10, i % 10) = static_cast<float>(i);
  d.at<float>(0, 0) = std::nanf("");
  d.at<float>(9, 9) = 1e6f;  // one outlier must not compress the ramp
  EXPECT_NEAR(finite_quantile(d, 0.99), 98.0, 1e-6);
  const cv::Mat c = colorize_disparity(d);
  ASSERT_EQ(c.type(), CV_8UC3);
  ASSERT_EQ(c.size(), d.size());
  EXPECT_EQ(c.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_NE(c.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(c.at<cv::Vec3b>(9, 9), c.at<cv::Vec3b>(9, 8));  // both at or above the range: clamped to the top
  EXPECT_NE(c.at<cv::Vec3b>(1, 0), c.at<cv::Vec3b>(5, 0));
  // A given range is used as is.
  const cv::Mat fixed = colorize_disparity(d, 1000.0);
  EXPECT_NE(fixed.at<cv::Vec3b>(9, 8), c.at<cv::Vec3b>(9, 8));
}

TEST(Colormap, AllInvalidIsBlack) {
  const cv::Mat d(3, 3, CV_32FC1, cv::Scalar(std::nanf("")));
  EXPECT_EQ(cv::countNonZero(colorize_disparity(d).reshape(1)), 0);
  EXPECT_EQ(finite_quantile(d, 0.5), 0.0);
}

TEST(Ply, SkipsNanPointsAndWritesBinaryLittleEndian) {
  ScratchDir dir;
  cv::Mat points(2, 2, CV_32FC3, cv::Scalar(1.f, 2.f, 3.f));
  points.at<cv::Vec3f>(0, 1) = cv::Vec3f(std::nanf(""), 0, 0);
  points.at<cv::Vec3f>(1, 1) = cv::Vec3f(-0.5f, 0.25f, 8.f);
  cv::Mat colors(2, 2, CV_8UC3, cv::Scalar(10, 20, 30));  // BGR
  EXPECT_EQ(write_ply(dir.file("c.ply"), points, colors), 3u);
  const std::string bytes = test::read_file(dir.file("c.ply"));
  const std::string end = "end_header\n";
  const auto body = bytes.find(end) + end.size();
  const std::string header = bytes.substr(0, body);
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(header.find("element vertex 3\n"), std::string::npos);
  ASSERT_EQ(bytes.size() - body, 3u * 15u);
  float xyz[3];
  std::memcpy(xyz, bytes.data() + body + 2 * 15, sizeof(xyz));
  EXPECT_EQ(xyz[0], -0.5f);
  EXPECT_EQ(xyz[1], 0.25f);
  EXPECT_EQ(xyz[2], 8.f);
  EXPECT_EQ(static_cast<unsigned char>(bytes[body + 12]), 30);  // red first
  EXPECT_EQ(static_cast<unsigned char>(bytes[body + 14]), 10);
  EXPECT_THROW(write_ply(dir.file("x.ply"), points, cv::Mat(3, 3, CV_8UC3)), std::invalid_argument);
}

TEST(Colormap, ErrorMapBandsFollowTheBadThresholds) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat gt = (cv::Mat_<float>(1, 8) << 10, 10, 10, 10, 10, 10, 10, nan);
  cv::Mat pred = (cv::Mat_<float>(1, 8) << 10.2f, 10.7f, 11.5f, 12.5f, 6.0f, nan, 10, 3);
  const cv::Mat e = colorize_disparity_error(pred, gt);
  ASSERT_EQ(e.type(), CV_8UC3);
  const auto at = [&](int x) { return e.at<cv::Vec3b>(0, x); };
  EXPECT_EQ(at(0), cv::Vec3b(0, 100, 0));    // 0.2 px: dark green
  EXPECT_EQ(at(1), cv::Vec3b(0, 200, 0));    // 0.7: green
  EXPECT_EQ(at(2), cv::Vec3b(0, 230, 230));  // 1.5: yellow
  EXPECT_EQ(at(3), cv::Vec3b(0, 140, 255));  // 2.5: orange
  EXPECT_EQ(at(4), cv::Vec3b(0, 0, 255));    // 4: red
  EXPECT_EQ(at(5), cv::Vec3b(255, 0, 255));  // hole: magenta
  EXPECT_EQ(at(6), cv::Vec3b(0, 100, 0));    // exact
  EXPECT_EQ(at(7), cv::Vec3b(0, 0, 0));      // no ground truth: black
  EXPECT_THROW(colorize_disparity_error(pred, cv::Mat::zeros(1, 7, CV_32F)), std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
