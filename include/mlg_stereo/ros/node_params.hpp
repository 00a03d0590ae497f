// The nodelet's static private parameters, read once at start.
#pragma once

#include <string>

#include <ros/node_handle.h>

#include "mlg_stereo/matchers/stereo_matcher.hpp"

namespace mlg_stereo {
namespace ros1 {

struct StaticParams {
  MatcherSpec matcher;                       // backend, model, config, device, precision, num_threads
  int queue_size = 5;                        // per input, for the synchronizer
  bool approximate_sync = false;             // ExactTime unless set
  double approximate_sync_max_interval = 0;  // seconds, 0 = the policy's default (unbounded)
  std::string image_transport = "raw";
  std::string depth_encoding = "32FC1";      // 32FC1 (metres, NaN) | 16UC1 (millimetres, 0)
  bool depth_rep117 = true;  // 32FC1: +Inf far, -Inf near, NaN no match; false: NaN only (always for 16UC1)
  double sync_warning_timeout = 5.0;         // seconds without a synchronized set before explaining why
  // Size of the dummy pair matched once at start, through the frame pipeline at the initial settings: the
  // camera's, so that the first frame finds the allocator pools and caches of its shapes.
  int warmup_width = 640;
  int warmup_height = 480;
};

// Reads ~backend, ~model, ... Returns an empty string, or why the parameters cannot be used.
std::string read_static_params(const ros::NodeHandle& private_nh, StaticParams* params);

}  // namespace ros1
}  // namespace mlg_stereo
