// The settings one frame is computed with. The worker copies them once per frame from the dynamic
// reconfigure state, so a change never splits a frame into old and new halves. ROS-free.
#pragma once

#include <string>
#include <vector>

namespace mlg_stereo {
namespace stereo_node {

struct FrameSettings {
  int iterations = 32;                // refinement iterations of iterative matchers, 1..64
  int max_disparity = 192;            // search range in matcher-input pixels, multiple of 32 in [32, 768]
  double input_scale = 1.0;           // resize before matching, (0, 1]
  double min_depth = 0.0;             // metres
  double max_depth = 1000.0;          // metres
  double confidence_threshold = 0.0;  // [0, 1]
  int point_cloud_decimation = 1;     // >= 1
  double points_max_rate = 0.0;       // Hz, 0 = every frame
};

// Nearest multiple of 32 within [32, 768].
int snap_max_disparity(int requested);

// `requested` brought into range; every value changed is described in *notes (for the log and diagnostics).
FrameSettings sanitize_settings(const FrameSettings& requested, std::vector<std::string>* notes);

}  // namespace stereo_node
}  // namespace mlg_stereo
