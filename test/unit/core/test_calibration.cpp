// Calibration parsing: Middlebury, KITTI object/raw, Karlsruhe, with errors naming file and key.
#include <filesystem>

#include <gtest/gtest.h>

#include "mlg_stereo/io/calibration.hpp"
#include "synthetic_pairs.hpp"

namespace mlg_stereo {
namespace {

using test::ScratchDir;

const char* kMiddlebury =
    "cam0=[1000.5 0 400.25; 0 1001 300.75; 0 0 1]\n"
    "cam1=[1000.5 0 450.5; 0 1001 300.75; 0 0 1]\n"
    "doffs=50.25\n"
    "baseline=120.5\n"
    "width=800\nheight=600\nndisp=256\n";

// KITTI object (training/calib/000000.txt) layout.
const char* kKittiObject =
    "P0: 7.215377e+02 0.000000e+00 6.095593e+02 0.000000e+00 0.000000e+00 7.215377e+02 1.728540e+02 "
    "0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 0.000000e+00\n"
    "P1: 7.215377e+02 0.000000e+00 6.095593e+02 -3.875744e+02 0.000000e+00 7.215377e+02 1.728540e+02 "
    "0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 0.000000e+00\n"
    "P2: 7.215377e+02 0.000000e+00 6.095593e+02 4.485728e+01 0.000000e+00 7.215377e+02 1.728540e+02 "
    "2.163791e-01 0.000000e+00 0.000000e+00 1.000000e+00 2.745884e-03\n"
    "P3: 7.215377e+02 0.000000e+00 6.095593e+02 -3.395242e+02 0.000000e+00 7.215377e+02 1.728540e+02 "
    "2.199936e+00 0.000000e+00 0.000000e+00 1.000000e+00 2.729905e-03\n"
    "R0_rect: 9.999239e-01 9.837760e-03 -7.445048e-03 -9.869795e-03 9.999421e-01 -4.278459e-03 "
    "7.402527e-03 4.351614e-03 9.999631e-01\n";

void expect_error(const std::string& path, const std::string& text, const std::string& fragment) {
  test::write_file(path, text);
  try {
    load_calibration(path);
    FAIL() << "accepted, expected an error about " << fragment;
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  }
}

TEST(Calibration, Middlebury) {
  ScratchDir dir;
  test::write_file(dir.file("calib.txt"), kMiddlebury);
  const StereoCalibration c = load_calibration(dir.file("calib.txt"));
  EXPECT_DOUBLE_EQ(c.fx, 1000.5);
  EXPECT_DOUBLE_EQ(c.fy, 1001);
  EXPECT_DOUBLE_EQ(c.cx_left, 400.25);
  EXPECT_DOUBLE_EQ(c.cx_right, 450.5);
  EXPECT_DOUBLE_EQ(c.cy, 300.75);
  EXPECT_DOUBLE_EQ(c.baseline_m, 0.1205);
  // Middlebury's own formula: Z = baseline * f / (d + doffs) agrees with ours for d_raw = d.
  EXPECT_DOUBLE_EQ(c.doffs(), -50.25);
}

TEST(Calibration, MiddleburyErrorsNameKey) {
  ScratchDir dir;
  const std::string path = dir.file("calib.txt");
  expect_error(path, "cam0=[1 0 2; 0 1 3; 0 0 1]\ncam1=[1 0 2; 0 1 3; 0 0 1]\n", "'baseline'");
  expect_error(path, "cam0=[1 0 2; 0 1 3; 0 0 1]\nbaseline=10\n", "'cam1'");
  expect_error(path, "cam0=[1 0 2; 0 1 3; 0 0 1]\ncam1=[1 0 2; 0 1 3; 0 0 1]\nbaseline=ten\n", "'baseline'");
  expect_error(path, "cam0=[1 0 2; 0 1; 0 0 1]\ncam1=[1 0 2; 0 1 3; 0 0 1]\nbaseline=10\n", "'cam0'");
  expect_error(path, "cam0=[1 0 2; 0 1 3; 0 0 1]\ncam1=[1 0 2; 0 1 3; 0 0 1]\ndoffs=5\nbaseline=10\n", "'doffs'");
  expect_error(path, "cam0=[0 0 2; 0 1 3; 0 0 1]\ncam1=[0 0 2; 0 1 3; 0 0 1]\nbaseline=10\n", "fx");
}

TEST(Calibration, KittiObject) {
  ScratchDir dir;
  test::write_file(dir.file("000000.txt"), kKittiObject);
  const StereoCalibration c = load_calibration(dir.file("000000.txt"));
  EXPECT_DOUBLE_EQ(c.fx, 721.5377);
  EXPECT_DOUBLE_EQ(c.cx_left, 609.5593);
  EXPECT_DOUBLE_EQ(c.cx_right, 609.5593);
  EXPECT_DOUBLE_EQ(c.cy, 172.854);
  EXPECT_NEAR(c.baseline_m, (44.85728 + 339.5242) / 721.5377, 1e-12);  // ~0.5327 m
}

TEST(Calibration, KittiRawCamToCam) {
  ScratchDir dir;
  const std::string text =
      "calib_time: 09-Jan-2012 13:57:47\ncorner_dist: 9.950000e-02\n"
      "S_rect_02: 1.242000e+03 3.750000e+02\n"
      "P_rect_02: 7.215377e+02 0.000000e+00 6.095593e+02 4.485728e+01 0.000000e+00 7.215377e+02 "
      "1.728540e+02 2.163791e-01 0.000000e+00 0.000000e+00 1.000000e+00 2.745884e-03\n"
      "P_rect_03: 7.215377e+02 0.000000e+00 6.095593e+02 -3.395242e+02 0.000000e+00 7.215377e+02 "
      "1.728540e+02 2.199936e+00 0.000000e+00 0.000000e+00 1.000000e+00 2.729905e-03\n";
  test::write_file(dir.file("calib_cam_to_cam.txt"), text);
  const StereoCalibration c = load_calibration(dir.file("calib_cam_to_cam.txt"));
  EXPECT_NEAR(c.baseline_m, 0.53272, 1e-4);
  const std::string broken = text.substr(0, text.find("P_rect_03")) + "P_rect_03: 7.2e+02 0 6.0e+02\n";
  expect_error(dir.file("calib_cam_to_cam.txt"), broken, "'P_rect_03'");
}

TEST(Calibration, KittiErrors) {
  ScratchDir dir;
  const std::string path = dir.file("calib.txt");
  expect_error(path, "P2: 1 0 2 0 0 1 3 0 0 0 1 0\nP3: 1 0 2 0 0 1 3 0 0 0 1 zero\n", "'P3'");
  // Right camera left of the left one: negative baseline.
  expect_error(path, "P2: 1 0 2 -1 0 1 3 0 0 0 1 0\nP3: 1 0 2 0 0 1 3 0 0 0 1 0\n", "baseline");
  expect_error(path, "hello world\n", "unrecognised format");
  expect_error(path, "", "unrecognised format");
  try {
    load_calibration(dir.file("missing.txt"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.txt"), std::string::npos);
  }
}

TEST(Calibration, Eth3dDeliveryArea) {
  const std::string path = test::shared_data("eth3d_two_view_images/delivery_area_2l/calib.txt");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "../shared absent: " << path;
  const StereoCalibration c = load_calibration(path);
  EXPECT_DOUBLE_EQ(c.fx, 541.764);
  EXPECT_DOUBLE_EQ(c.cx_left, 553.682);
  EXPECT_DOUBLE_EQ(c.cx_right, 553.682);
  EXPECT_DOUBLE_EQ(c.cy, 232.397);
  EXPECT_NEAR(c.baseline_m, 0.0598896, 1e-12);
}

TEST(Calibration, KarlsruheUsesRoiMatrices) {
  const std::string path = test::shared_data("karlsruhe_0023/calib.txt");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "../shared absent: " << path;
  const StereoCalibration c = load_calibration(path);
  EXPECT_DOUBLE_EQ(c.fx, 645.2401);
  EXPECT_DOUBLE_EQ(c.cx_left, 635.9587);
  EXPECT_DOUBLE_EQ(c.cx_right, 635.9587);
  EXPECT_DOUBLE_EQ(c.cy, 194.1291);
  EXPECT_NEAR(c.baseline_m, 368.2632 / 645.2401, 1e-12);  // 0.5707 m
}

}  // namespace
}  // namespace mlg_stereo
