#include "mlg_stereo/ros/camera_validation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "mlg_stereo/ros/message_conversion.hpp"

namespace mlg_stereo {
namespace ros1 {
namespace {

InputCheck fail(const std::string& topic, const std::string& code, const std::string& reason) {
  InputCheck check;
  check.topic = topic;
  check.code = code;
  check.reason = reason;
  return check;
}

std::string size_text(uint32_t width, uint32_t height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

// Values copied from one calibration file agree to printing precision, not bit for bit.
bool nearly_equal(double a, double b) {
  return std::abs(a - b) <= 1e-6 * std::max({1.0, std::abs(a), std::abs(b)});
}

std::string image_buffer_fault(const sensor_msgs::Image& image) {
  if (!is_supported_encoding(image.encoding)) {
    return "unsupported encoding '" + image.encoding + "' (expected " + supported_encodings_text() + ")";
  }
  if (image.width == 0 || image.height == 0) return "empty image (" + size_text(image.width, image.height) + ")";
  const uint64_t row = static_cast<uint64_t>(image.width) * bytes_per_pixel(image.encoding);
  if (image.step < row) {
    return "step " + std::to_string(image.step) + " is shorter than a row (" + std::to_string(row) + " bytes)";
  }
  if (image.data.size() < static_cast<uint64_t>(image.step) * image.height) {
    return "data holds " + std::to_string(image.data.size()) + " bytes, step x height needs " +
           std::to_string(static_cast<uint64_t>(image.step) * image.height);
  }
  return {};
}

// The rectified projection must exist: all-zero P means an uncalibrated camera.
std::string projection_fault(const sensor_msgs::CameraInfo& info) {
  const auto& P = info.P;
  for (double v : P) {
    if (!std::isfinite(v)) return "P contains a non-finite value";
  }
  if (!(P[0] > 0.0) || !(P[5] > 0.0)) {
    return "rectified projection P has fx = " + std::to_string(P[0]) + ", fy = " + std::to_string(P[5]) +
           " (must be > 0: is the camera calibrated?)";
  }
  return {};
}

std::string info_matches_image(const sensor_msgs::CameraInfo& info, const sensor_msgs::Image& image) {
  if (info.width == image.width && info.height == image.height) return {};
  return "camera_info is " + size_text(info.width, info.height) + " but its image is " +
         size_text(image.width, image.height);
}

// fromCameraInfo's asserts, as checks: the right camera must share frame, fx, fy and cy with the left.
InputCheck check_pair_consistency(const sensor_msgs::CameraInfo& left, const sensor_msgs::CameraInfo& right,
                                  const InputTopics& topics) {
  const char* names[] = {"fx", "fy", "cy"};
  const double lv[] = {left.P[0], left.P[5], left.P[6]};
  const double rv[] = {right.P[0], right.P[5], right.P[6]};
  for (int i = 0; i < 3; ++i) {
    if (!nearly_equal(lv[i], rv[i])) {
      std::ostringstream text;
      text << names[i] << " of the rectified pair differ (left " << lv[i] << ", right " << rv[i]
           << "): not a rectified stereo pair";
      return fail(topics.right_info, names[i], text.str());
    }
  }
  InputCheck ok;
  ok.ok = true;
  // Outputs are in the left optical frame whatever the right camera's frame is called.
  if (left.header.frame_id != right.header.frame_id) {
    ok.warning = topics.right_info + ": frame_id '" + right.header.frame_id + "' differs from the left camera_info's '" +
                 left.header.frame_id + "'; ignored, the outputs are in the left frame '" + left.header.frame_id + "'";
  }
  return ok;
}

}  // namespace

double baseline_from_info(const sensor_msgs::CameraInfo& right_info) {
  return -right_info.P[3] / right_info.P[0];
}

InputCheck check_stereo_inputs(const sensor_msgs::Image& left_image, const sensor_msgs::CameraInfo& left_info,
                               const sensor_msgs::Image& right_image, const sensor_msgs::CameraInfo& right_info,
                               const InputTopics& topics) {
  std::string fault = image_buffer_fault(left_image);
  if (!fault.empty()) return fail(topics.left_image, "image", fault);
  fault = image_buffer_fault(right_image);
  if (!fault.empty()) return fail(topics.right_image, "image", fault);
  if (left_image.encoding != right_image.encoding) {
    return fail(topics.right_image, "encoding_pair",
                "encoding '" + right_image.encoding + "' differs from the left image's '" + left_image.encoding + "'");
  }
  if (left_image.width != right_image.width || left_image.height != right_image.height) {
    return fail(topics.right_image, "size_pair",
                "image is " + size_text(right_image.width, right_image.height) + " but the left image is " +
                    size_text(left_image.width, left_image.height));
  }
  fault = info_matches_image(left_info, left_image);
  if (!fault.empty()) return fail(topics.left_info, "info_size", fault);
  fault = info_matches_image(right_info, right_image);
  if (!fault.empty()) return fail(topics.right_info, "info_size", fault);
  fault = projection_fault(left_info);
  if (!fault.empty()) return fail(topics.left_info, "projection", fault);
  fault = projection_fault(right_info);
  if (!fault.empty()) return fail(topics.right_info, "projection", fault);

  InputCheck check = check_pair_consistency(left_info, right_info, topics);
  if (!check.ok) return check;

  const double baseline = baseline_from_info(right_info);
  if (!(baseline > 0.0)) {
    std::ostringstream text;
    text << "baseline T = -P[3]/fx = " << baseline
         << " m must be > 0 (left and right swapped, or P[3] of the wrong sign?)";
    return fail(topics.right_info, "baseline", text.str());
  }
  StereoCalibration& calib = check.calibration;
  calib.fx = left_info.P[0];
  calib.fy = left_info.P[5];
  calib.cx_left = left_info.P[2];
  calib.cx_right = right_info.P[2];
  calib.cy = left_info.P[6];
  calib.baseline_m = baseline;
  try {
    calib.validate();
  } catch (const std::exception& e) {
    return fail(topics.right_info, "calibration", e.what());
  }
  return check;
}

}  // namespace ros1
}  // namespace mlg_stereo
