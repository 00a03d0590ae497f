// One synchronized input set, as handed from the subscriber callbacks to the inference worker.
#pragma once

#include <chrono>
#include <string>

#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

namespace mlg_stereo {
namespace ros1 {

struct StereoFrame {
  sensor_msgs::ImageConstPtr left_image;
  sensor_msgs::CameraInfoConstPtr left_info;
  sensor_msgs::ImageConstPtr right_image;
  sensor_msgs::CameraInfoConstPtr right_info;
  std::chrono::steady_clock::time_point received{};  // when the set was complete, for the queue latency
};

// Resolved names of the four inputs, for log messages that tell the user which topic is at fault.
struct InputTopics {
  std::string left_image;
  std::string left_info;
  std::string right_image;
  std::string right_info;
};

}  // namespace ros1
}  // namespace mlg_stereo
