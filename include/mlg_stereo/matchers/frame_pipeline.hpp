// One entry point per frame for every caller (the node and its warm-up, infer, eval, stream): the stream's
// state (warm start or cold), the matching scale, the match and the stages after it. ROS-free.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "mlg_stereo/matchers/stereo_stream.hpp"

namespace mlg_stereo {

// The stream a frame belongs to: with a StereoStream the frame starts from the previous one's result while the
// stream is continuous and options.warm_start is on; without one every frame is matched on its own.
struct StreamContext {
  StereoStream* stream = nullptr;
  double stamp_s = 0;
  std::string calibration;  // any text that changes when the calibration does
};

// options.max_disparity in input pixels, options.input_scale the matching scale (kAutomaticScale: automatic),
// options.convergence_px in input pixels. Throws what the matcher throws (the stream then starts cold).
StreamStep match_frame(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                       const MatchOptions& options, const StreamContext& stream = StreamContext());

}  // namespace mlg_stereo
