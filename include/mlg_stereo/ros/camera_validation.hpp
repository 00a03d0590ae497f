// Checks of one input set before any maths: encodings, buffer sizes, image/camera_info agreement and the
// stereo pair's consistency. Replaces image_geometry::StereoCameraModel::fromCameraInfo, whose asserts
// abort the process on the inconsistent input that real drivers publish.
#pragma once

#include <string>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "mlg_stereo/geometry/stereo_geometry.hpp"
#include "mlg_stereo/ros/stereo_frame.hpp"

namespace mlg_stereo {
namespace ros1 {

struct InputCheck {
  bool ok = false;
  StereoCalibration calibration;  // valid when ok
  std::string topic;              // the input at fault
  std::string code;               // short key of the fault, for per-fault log throttling
  std::string reason;             // what is wrong, for the log
  // Set when ok but something is unusual and harmless, e.g. a right frame_id that differs from the left one
  // (ZED and RealSense drivers publish each camera in its own optical frame); the node says it once.
  std::string warning;
};

InputCheck check_stereo_inputs(const sensor_msgs::Image& left_image, const sensor_msgs::CameraInfo& left_info,
                               const sensor_msgs::Image& right_image, const sensor_msgs::CameraInfo& right_info,
                               const InputTopics& topics);

// T = -P_right[3] / fx_right (metres); stereo_msgs and stereo_image_proc use this sign convention.
double baseline_from_info(const sensor_msgs::CameraInfo& right_info);

}  // namespace ros1
}  // namespace mlg_stereo
