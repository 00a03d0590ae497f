#include "mlg_stereo/matchers/frame_pipeline.hpp"

namespace mlg_stereo {

StreamStep match_frame(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right,
                       const MatchOptions& options, const StreamContext& stream) {
  if (stream.stream) {
    StreamOptions o = stream.stream->options();
    o.warm_start = options.warm_start;
    o.convergence_px = options.convergence_px;
    stream.stream->set_options(o);
    return stream.stream->match(matcher, left, right, stream.stamp_s, stream.calibration, options,
                                options.input_scale);
  }
  StreamStep step;
  step.cold_reason = "no stream";
  step.match = match_input_range(matcher, left, right, options, options.input_scale);
  return step;
}

}  // namespace mlg_stereo
