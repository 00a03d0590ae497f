// Rectified stereo calibration from the text formats of public data sets, converted to StereoCalibration
// (pixels and metres, cx_left/cx_right kept separately so the principal-point offset is applied once).
#pragma once

#include <string>

#include "mlg_stereo/geometry/stereo_geometry.hpp"

namespace mlg_stereo {

// Middlebury calib.txt: cam0=[f 0 cx0; 0 f cy; 0 0 1], cam1=[...], doffs (= cx1 - cx0, checked when present),
// baseline in millimetres. `source` names the origin in error messages.
StereoCalibration parse_middlebury_calibration(const std::string& text, const std::string& source);

// "key: 12 numbers" projection matrices (3x4, row major) of a rectified pair. Tries, in order:
//   P1_roi/P2_roi (Karlsruhe 2010 sequences, images cropped to the ROI), P_rect_02/P_rect_03 (KITTI raw
//   calib_cam_to_cam.txt), P2/P3 (KITTI object/odometry calib files), P1/P2 (Karlsruhe full frame).
// Tx_i = P_i[0][3] / P_i[0][0] and baseline = Tx_left - Tx_right.
StereoCalibration parse_kitti_calibration(const std::string& text, const std::string& source);

// Reads the file and detects its format (cam0= lines: Middlebury; P...: lines: KITTI/Karlsruhe). Throws
// std::runtime_error naming the file and the missing or unparsable key; the result is validated.
StereoCalibration load_calibration(const std::string& path);

}  // namespace mlg_stereo
