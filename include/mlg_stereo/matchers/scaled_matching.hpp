// Matching at a reduced resolution with results at the input's: the speed dial of the node's input_scale and
// of `mlg_stereo infer --scale`, and the way to keep a wide pair within a model's trained disparity range.
#pragma once

#include <opencv2/core.hpp>

#include "mlg_stereo/matchers/stereo_matcher.hpp"

namespace mlg_stereo {

// The size images are matched at for a given scale, clamped to (0, 1] (at least 1 x 1).
cv::Size matching_size(const cv::Size& input, double scale);

// The input_scale value that asks for the automatic choice.
constexpr double kAutomaticScale = 0.0;

// The scale at which a range of `max_disparity` input px fits a model trained for `trained_max_disparity`
// px: min(1, trained / requested); 1 when the backend has no trained range (0) or the request is <= 0.
double automatic_scale(int max_disparity, int trained_max_disparity);

struct ScaledMatch {
  // At input size: disparity in input pixels (NaN = no estimate), confidence in [0, 1] or empty.
  MatchResult result;
  double scale_back = 1.0;          // W_in / W_matched, applied to the matcher's disparity
  double max_disparity_used = 0.0;  // the searched range in input pixels
  double scale = 1.0;               // the scale that ran (matched width / input width, before rounding)
  bool automatic = false;           // chosen by automatic_scale
};

// Resizes left and right (area averaging) to matching_size(scale), matches, and runs the matcher's stages
// (matchers/disparity_stages.hpp: the refinements and the fusion at the matched size, then upsampling to the
// input size by nearest neighbour, the disparity multiplied by scale_back). options.max_disparity is in
// matched pixels; options.initial_disparity (input size) and options.convergence_px are in input pixels, like
// the result, and converted here; the result's last_update_px is in input pixels too. Stage times: "resize",
// "match", "match/<the backend's stage>", and each stage after matching under its name. Throws what the
// matcher throws.
ScaledMatch match_at_scale(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                           const MatchOptions& options, double scale);

// As match_at_scale, but options.max_disparity is in input pixels (as stereo_image_proc's range) and scale
// may be kAutomaticScale: automatic_scale(range, matcher.trained_max_disparity()), raised where needed so
// that neither side drops below matcher.minimum_side(). The matched range is the input range times the
// matched/input width ratio, rounded up.
ScaledMatch match_input_range(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                              const MatchOptions& options, double scale);

}  // namespace mlg_stereo
