// Matching at a reduced resolution with results at the input's: the speed dial of the node's input_scale and
// of `mlg_stereo infer --scale`, and the way to keep a wide pair within a model's trained disparity range.
#pragma once

#include <opencv2/core.hpp>

#include "mlg_stereo/matchers/stereo_matcher.hpp"

namespace mlg_stereo {

// The size images are matched at for a given scale, clamped to (0, 1] (at least 1 x 1).
cv::Size matching_size(const cv::Size& input, double scale);

struct ScaledMatch {
  // At input size: disparity in input pixels (NaN = no estimate), confidence in [0, 1] or empty.
  MatchResult result;
  double scale_back = 1.0;          // W_in / W_matched, applied to the matcher's disparity
  double max_disparity_used = 0.0;  // the searched range in input pixels
};

// Resizes left and right (area averaging) to matching_size(scale), matches, and brings disparity and
// confidence back to input size by nearest neighbour (no blending across depth edges, NaN kept), the
// disparity multiplied by scale_back. options.max_disparity is in matched pixels. Stage times: "resize",
// "match", "match/<stage>". Throws what the matcher throws.
ScaledMatch match_at_scale(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                           const MatchOptions& options, double scale);

}  // namespace mlg_stereo
