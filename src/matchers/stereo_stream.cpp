#include "mlg_stereo/matchers/stereo_stream.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "mlg_stereo/io/image_io.hpp"

namespace mlg_stereo {
namespace {

std::string format(const char* pattern, double value) {
  char text[64];
  std::snprintf(text, sizeof(text), pattern, value);
  return text;
}

// Every setting that changes what the matcher computes (the whole table): the previous result is no start
// under others.
std::string settings_key(const MatchOptions& options, double scale) {
  return describe_settings(options) + format(" scale=%.6f", scale);
}

}  // namespace

cv::Mat stream_thumbnail(const cv::Mat& image) {
  cv::Mat small;
  cv::resize(to_grey8(image), small, cv::Size(32, 24), 0, 0, cv::INTER_AREA);
  return small;
}

StereoStream::StereoStream(StreamOptions options) : options_(options) { set_options(options); }

void StereoStream::set_options(const StreamOptions& options) {
  if (!(options.max_gap_s > 0) || !(options.max_photometric_change > 0) || !(options.convergence_px >= 0)) {
    throw std::invalid_argument("stream: max_gap_s and max_photometric_change must be > 0 and convergence_px >= 0, got " +
                                format("%g", options.max_gap_s) + ", " + format("%g", options.max_photometric_change) +
                                ", " + format("%g", options.convergence_px));
  }
  if (options.warm_start != options_.warm_start) reset("warm start switched");
  options_ = options;
}

void StereoStream::reset(const std::string& reason) {
  previous_disparity_.release();
  pending_reset_ = reason;
}

std::string StereoStream::discontinuity(const cv::Mat& left, double stamp_s, const std::string& calibration,
                                        const std::string& settings, double* change) const {
  *change = 0;
  if (!pending_reset_.empty()) return pending_reset_;
  if (previous_disparity_.empty()) return "no previous result";
  const double gap = stamp_s - previous_stamp_;
  if (gap < 0) return format("stamp went back %.3f s", -gap);
  if (gap > options_.max_gap_s) return format("stamp gap %.2f s", gap);
  if (left.size() != previous_disparity_.size()) return "size";
  if (calibration != previous_calibration_) return "calibration";
  if (settings != previous_settings_) return "settings";
  *change = cv::norm(stream_thumbnail(left), previous_thumbnail_, cv::NORM_L1) / (32.0 * 24.0);
  if (*change > options_.max_photometric_change) return format("photometric change %.1f", *change);
  return "";
}

StreamStep StereoStream::match(StereoMatcher& matcher, const cv::Mat& left, const cv::Mat& right, double stamp_s,
                               const std::string& calibration, const MatchOptions& options, double scale) {
  const std::string settings = settings_key(options, scale);
  StreamStep step;
  step.cold_reason = options_.warm_start
                         ? discontinuity(left, stamp_s, calibration, settings, &step.photometric_change)
                         : "warm start off";
  step.warm = step.cold_reason.empty();
  MatchOptions run = options;
  run.convergence_px = options_.convergence_px;
  if (step.warm) run.initial_disparity = previous_disparity_;
  previous_disparity_.release();  // a frame that throws leaves the stream cold
  step.match = match_input_range(matcher, left, right, run, scale);
  step.warm = step.warm && step.match.result.warm_started;  // backends without warm start: always cold
  if (!step.warm && step.cold_reason.empty()) step.cold_reason = "backend has no warm start";
  pending_reset_.clear();
  previous_disparity_ = step.match.result.disparity;
  previous_thumbnail_ = stream_thumbnail(left);
  previous_stamp_ = stamp_s;
  previous_calibration_ = calibration;
  previous_settings_ = settings;
  return step;
}

}  // namespace mlg_stereo
