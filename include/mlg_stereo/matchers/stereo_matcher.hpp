// The one interface every disparity backend (mlg, sgbm, torchscript) implements. It deliberately has no
// libtorch types so that the ROS layer and the command line compile without torch headers.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mlg_stereo/common/frame_settings_table.hpp"
#include "mlg_stereo/common/share_paths.hpp"

namespace mlg_stereo {

class DisparityStage;
using DisparityStages = std::vector<std::shared_ptr<DisparityStage>>;

// Per-call settings: the table's (common/frame_settings_table.hpp) and what a caller adds per frame. Changing
// them never reloads weights. The frame pipeline (matchers/frame_pipeline.hpp) reads max_disparity in input
// pixels and input_scale; a backend's match() is given the matched images and reads max_disparity in their
// pixels.
struct MatchOptions : MatchSettings {
  MatchOptions() = default;
  explicit MatchOptions(const MatchSettings& settings) : MatchSettings(settings) {}
  // Iterative backends: stop refining when the next iteration would end after this many ms from the start
  // of match() (at least one iteration runs); 0 = no budget. iterations_used says how many ran.
  double time_budget_ms = 0;
  // Warm start (iterative backends; others ignore it): a disparity of the same view and size as the inputs
  // of match(), px, NaN where unknown, usually the previous frame's result (matchers/stereo_stream.hpp).
  cv::Mat initial_disparity;
};

struct MatchResult {
  cv::Mat disparity;   // CV_32FC1, left view, input size; NaN where the backend has no estimate
  cv::Mat confidence;  // CV_32FC1 in [0, 1], same size, or empty when the backend has none
  int max_disparity_used = 0;                 // after rounding and clamping
  int iterations_used = 0;                    // 0 for non-iterative backends
  double last_update_px = -1;                 // iterative backends with convergence_px: last mean |update|
  bool warm_started = false;                  // the backend started from options.initial_disparity
  std::map<std::string, double> stage_ms;     // wall time per stage, for diagnostics and benchmarks
};

// How to build a matcher. Only the fields that the backend needs are read.
struct MatcherSpec {
  std::string backend = "mlg";     // mlg | sgbm | torchscript
  std::string model;               // weights file (mlg: .safetensors; torchscript: .pt); empty = default
  std::string config;              // mlg only: configuration name for random weights (plumbing, speed checks)
  std::string device = "cpu";      // cpu | cuda | cuda:N
  std::string precision = "auto";  // auto | fp32 | fp16 | bf16 (auto: mlg bf16 features on AVX512-BF16 CPUs)
  int num_threads = 0;             // 0 = all cores
  // The SGBM parameters (matchers/sgbm_matcher.hpp sgbm_preset), stereo_image_proc | opencv: the sgbm backend's
  // (stereo_image_proc's by default, the disparity its users know), and the SGBM fusion's of the backends that
  // run it (mlg, torchscript: OpenCV's recommended settings, chosen on the selection set, docs/training.md).
  std::string sgbm_preset = "stereo_image_proc";
  std::string fusion_sgbm_preset = "opencv";
};

class StereoMatcher {
 public:
  virtual ~StereoMatcher() = default;
  virtual std::string name() const = 0;
  // left, right: CV_8UC1, CV_8UC3 (BGR), CV_16UC1 or CV_8UC4 (BGRA), same size. Throws std::invalid_argument
  // on inputs it cannot use, std::runtime_error on failures of the backend.
  virtual MatchResult match(const cv::Mat& left, const cv::Mat& right, const MatchOptions& options) = 0;
  // Largest disparity (matched px) the backend was trained for; 0 when it has no such limit (SGBM) or its
  // model file does not say. What the automatic input scale fits the requested range into.
  virtual int trained_max_disparity() const { return 0; }
  // Smallest image (width and height, px) the backend accepts: the automatic scale never goes below it.
  virtual int minimum_side() const { return 1; }
  // The stages after matching that this backend's output goes through, in order (matchers/disparity_stages.hpp:
  // standard_stages for mlg and torchscript); the frame pipeline runs them. By default upsampling to the
  // input size only, as for a backend whose output is final at its resolution (SGBM).
  virtual const DisparityStages& stages() const;
  // Whether options.learned_refinement has anything to run (mlg with a model file that carries one).
  bool has_learned_refinement() const;
  // One line on how the backend's compute library runs on this machine (mlg: the libtorch operator check,
  // network/ops/operator_check.hpp), and whether all is right; "" and true for backends without one.
  virtual std::string runtime_report() const { return ""; }
  virtual bool runtime_all_right() const { return true; }
};

// The backend names create_matcher knows, in the order the help texts list them: the one list that the
// command line, the node's parameter check and the factory use.
const std::vector<std::string>& matcher_backends();
// "mlg, sgbm, torchscript", for messages.
std::string matcher_backends_text();

// Builds the backend named by spec.backend. Throws std::runtime_error naming the file or value at fault, so
// that a node fails at start rather than on its first frame.
std::unique_ptr<StereoMatcher> create_matcher(const MatcherSpec& spec);

// The shipped model files and their lookup (kDefaultModelFile, find_default_model, ...): common/share_paths.hpp.

}  // namespace mlg_stereo
