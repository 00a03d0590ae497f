// Disparity to depth and points against hand-computed values, on a rig with cx_left != cx_right.
#include <cmath>

#include <gtest/gtest.h>

#include "mlg_stereo/geometry/stereo_geometry.hpp"

namespace mlg_stereo {
namespace {

// doffs = cx_left - cx_right = 20 px; fx * B = 50 px m.
StereoCalibration verged_rig() {
  StereoCalibration c;
  c.fx = 500;
  c.fy = 400;
  c.cx_left = 320;
  c.cx_right = 300;
  c.cy = 240;
  c.baseline_m = 0.1;
  return c;
}

cv::Mat single(int width, int x, float d) {
  cv::Mat disp(4, width, CV_32FC1, cv::Scalar(std::nanf("")));
  disp.at<float>(1, x) = d;
  return disp;
}

TEST(Geometry, DepthAppliesPrincipalPointOffsetOnce) {
  const cv::Mat depth = disparity_to_depth(single(400, 100, 45.f), verged_rig());
  // Z = 500 * 0.1 / (45 - 20) = 2
  EXPECT_NEAR(depth.at<float>(1, 100), 2.0f, 1e-6);
  EXPECT_TRUE(std::isnan(depth.at<float>(0, 0)));
}

TEST(Geometry, PointsUseLeftPrincipalPointAndFy) {
  const cv::Mat points = disparity_to_points(single(400, 100, 45.f), verged_rig());
  const cv::Vec3f p = points.at<cv::Vec3f>(1, 100);
  EXPECT_NEAR(p[0], (100 - 320) * 2.0 / 500, 1e-6);  // -0.88
  EXPECT_NEAR(p[1], (1 - 240) * 2.0 / 400, 1e-6);    // -1.195
  EXPECT_NEAR(p[2], 2.0, 1e-6);
  EXPECT_TRUE(std::isnan(points.at<cv::Vec3f>(0, 0)[0]));
}

TEST(Geometry, FyZeroMeansFx) {
  StereoCalibration c = verged_rig();
  c.fy = 0;
  const cv::Vec3f p = disparity_to_points(single(400, 100, 45.f), c).at<cv::Vec3f>(1, 100);
  EXPECT_NEAR(p[1], (1 - 240) * 2.0 / 500, 1e-6);
}

TEST(Geometry, DisparityAtOrBelowOffsetIsInvalid) {
  EXPECT_TRUE(std::isnan(disparity_to_depth(single(400, 100, 20.f), verged_rig()).at<float>(1, 100)));
  EXPECT_TRUE(std::isnan(disparity_to_depth(single(400, 100, 10.f), verged_rig()).at<float>(1, 100)));
}

TEST(Geometry, NegativeRawDisparityValidWhenOffsetNegative) {
  StereoCalibration c = verged_rig();
  c.cx_right = 340;  // doffs = -20: d_raw = -10 -> Z = 50 / 10 = 5
  EXPECT_NEAR(disparity_to_depth(single(400, 100, -10.f), c).at<float>(1, 100), 5.0f, 1e-6);
}

TEST(Geometry, MatchOutsideRightImageIsInvalid) {
  // x = 5, d = 30: x - d = -25 < 0, although d - doffs = 10 > 0 would give 5 m.
  EXPECT_TRUE(std::isnan(disparity_to_depth(single(400, 5, 30.f), verged_rig()).at<float>(1, 5)));
  // x = 30, d = 30: x - d = 0 is the first column of the right image, still valid.
  EXPECT_NEAR(disparity_to_depth(single(400, 30, 30.f), verged_rig()).at<float>(1, 30), 5.0f, 1e-6);
}

TEST(Geometry, DepthLimits) {
  DepthLimits limits;
  limits.min_depth_m = 1.0;
  limits.max_depth_m = 4.0;
  EXPECT_NEAR(disparity_to_depth(single(400, 100, 45.f), verged_rig(), limits).at<float>(1, 100), 2.0f, 1e-6);
  // 5 m > max
  EXPECT_TRUE(std::isnan(disparity_to_depth(single(400, 30, 30.f), verged_rig(), limits).at<float>(1, 30)));
  // d = 120 at x = 200: Z = 50 / 100 = 0.5 m < min
  EXPECT_TRUE(std::isnan(disparity_to_depth(single(400, 200, 120.f), verged_rig(), limits).at<float>(1, 200)));
  const cv::Mat p = disparity_to_points(single(400, 30, 30.f), verged_rig(), limits);
  EXPECT_TRUE(std::isnan(p.at<cv::Vec3f>(1, 30)[2]));
}

TEST(Geometry, InfiniteDisparityIsInvalid) {
  EXPECT_TRUE(std::isnan(disparity_to_depth(single(400, 100, INFINITY), verged_rig()).at<float>(1, 100)));
}

TEST(Geometry, ValidateNamesTheField) {
  StereoCalibration c = verged_rig();
  c.fx = 0;
  try {
    c.validate();
    FAIL() << "fx = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fx"), std::string::npos) << e.what();
  }
  c = verged_rig();
  c.baseline_m = -0.1;
  try {
    c.validate();
    FAIL() << "negative baseline accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("baseline"), std::string::npos) << e.what();
  }
  c = verged_rig();
  c.cy = NAN;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  EXPECT_THROW(disparity_to_depth(single(400, 1, 1.f), c), std::invalid_argument);
}

TEST(Geometry, RejectsWrongTypeAndLimits) {
  EXPECT_THROW(disparity_to_depth(cv::Mat(2, 2, CV_64FC1, cv::Scalar(1)), verged_rig()), std::invalid_argument);
  DepthLimits bad;
  bad.min_depth_m = 5;
  bad.max_depth_m = 1;
  EXPECT_THROW(disparity_to_depth(single(400, 1, 1.f), verged_rig(), bad), std::invalid_argument);
}

TEST(Geometry, ScaledKeepsBaselineAndDepth) {
  const StereoCalibration half = verged_rig().scaled(0.5);
  EXPECT_DOUBLE_EQ(half.fx, 250);
  EXPECT_DOUBLE_EQ(half.fy, 200);
  EXPECT_DOUBLE_EQ(half.cx_left, 160);
  EXPECT_DOUBLE_EQ(half.cx_right, 150);
  EXPECT_DOUBLE_EQ(half.cy, 120);
  EXPECT_DOUBLE_EQ(half.baseline_m, 0.1);
  // The same scene point at half resolution has half the disparity and the same depth.
  EXPECT_NEAR(disparity_to_depth(single(200, 50, 22.5f), half).at<float>(1, 50), 2.0f, 1e-6);
  EXPECT_THROW(verged_rig().scaled(0), std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
