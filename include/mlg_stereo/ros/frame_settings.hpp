// The settings one frame is computed with. The worker copies them once per frame from the dynamic
// reconfigure state, so a change never splits a frame into old and new halves. ROS-free.
#pragma once

#include <string>
#include <vector>

#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/matchers/stereo_stream.hpp"

namespace mlg_stereo {
namespace ros1 {

struct FrameSettings {
  int iterations = live_camera::kIterations;  // refinement iterations of iterative matchers, 1..64
  int refinement_radius = ranges::kDefaultRefinementRadius;          // mlg: band of the full-resolution refinement, matched px, 0..16, 0 = off
  bool sgbm_fusion = true;             // mlg: SGBM's disparity where it answers and matches clearly better
  bool learned_refinement = true;      // mlg: the model file's learned full-resolution refinement, where it has one
  int max_disparity = 256;            // search range in input-image pixels, [16, 3072]
  double input_scale = 0.0;           // resize before matching, [0.1, 1], or 0 = automatic (kAutomaticScale)
  double min_depth = 0.0;             // metres
  double max_depth = 1000.0;          // metres
  double confidence_threshold = 0.0;  // [0, 1]
  int point_cloud_decimation = 1;     // >= 1
  double points_max_rate = 0.0;       // Hz, 0 = every frame
  double max_latency_ms = 0.0;        // per-frame budget from arrival to publication, 0 = off
  bool warm_start = live_camera::kWarmStart;  // start from the previous frame's result while the stream is continuous
  double convergence_px = live_camera::kConvergencePx;  // stop iterating below this mean update, input px, 0 = never
};

// `requested` brought into range; every value changed is described in *notes (for the log and diagnostics).
// A depth window that cannot work (min_depth >= max_depth) is refused as a whole: the previous window stays.
FrameSettings sanitize_settings(const FrameSettings& requested, std::vector<std::string>* notes,
                                const FrameSettings& previous = FrameSettings());

}  // namespace ros1
}  // namespace mlg_stereo
