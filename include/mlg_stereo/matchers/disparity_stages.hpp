// The stages after matching, declared once: an ordered list of named stages, each with the switch in
// MatchOptions that turns it on, run by the frame pipeline (matchers/scaled_matching.hpp) on every backend's
// output and timed under its name, which bench, the node's diagnostics and eval all read. Like OpenCV's
// ximgproc filters they need only the images and a disparity, so any backend can use them. ROS-free;
// OpenCV only (the learned refinement's stage, with libtorch, is in matchers/learned_refinement.hpp).
#pragma once

#include <map>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "mlg_stereo/common/stage_names.hpp"
#include "mlg_stereo/matchers/guided_refinement.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"

namespace mlg_stereo {

// What the stages work on: the views and the disparity at one resolution, the matched one until the
// upsampling stage brings everything to the input's.
struct StageFrame {
  cv::Mat grey_left, grey_right;  // CV_8UC1, the resolution of `disparity` (the right empty after the last stage)
  cv::Mat disparity;              // CV_32FC1, px of that resolution, NaN = no estimate
  cv::Mat confidence;             // CV_32FC1 in [0, 1] of that size, or empty
  int max_disparity = 0;          // the searched range, px of that resolution
  cv::Mat sgbm;                   // CV_32FC1: SGBM's disparity where the fusion ran at this resolution, else empty
  cv::Mat input_left, input_right;  // the input images (any type match() takes), for upsampling_to_input
  // The census of the grey views, made by the first stage that matches them (frame_census) and kept for the
  // others; `left` and `right` hold the views it was made from, so their buffers stay theirs while it is kept.
  struct CensusCache {
    cv::Mat left, right;
    std::shared_ptr<const CensusViews> views;
  } census;
};

// The census of frame.grey_left / grey_right: the cached one while the frame still holds the same views, else
// made now and cached (band refinement, fusion and averaging match the same two views: once a frame).
const CensusViews& frame_census(StageFrame& frame);

class DisparityStage {
 public:
  virtual ~DisparityStage() = default;
  // The stage's name in stage_ms (bench, diagnostics, eval).
  virtual std::string name() const = 0;
  // Whether the options switch it on.
  virtual bool enabled(const MatchOptions& options) const = 0;
  // Throws std::invalid_argument naming what is wrong with the frame.
  virtual void apply(StageFrame& frame, const MatchOptions& options) = 0;
};

// Semi-global matching in a band of options.refinement_radius px around the estimate (guided_refinement.hpp).
std::shared_ptr<DisparityStage> band_refinement_stage();
// SGBM (the named preset, matchers/sgbm_matcher.hpp) at the frame's range, fused where its census cost is
// clearly lower (sgbm_fusion.hpp) and kept in frame.sgbm for the learned refinement; options.sgbm_fusion.
std::shared_ptr<DisparityStage> sgbm_fusion_stage(const std::string& sgbm_preset);
// Disparity and confidence to the input's size, the disparity times input width / matched width; the left
// grey view becomes the input's, the right one is left empty (nothing after the last stage reads it; the
// early upsampling of refine_at_input_size makes both the input's). Always on; options.guided_upsampling:
// guided by the full-size left view (guided_upsampling.hpp), else by nearest neighbour (NaN kept either way).
std::shared_ptr<DisparityStage> upsampling_stage();

// The order chosen on the selection set (docs/training.md, "SGBM fusion"): band refinement, then the fusion
// (fusing first lets the band follow SGBM's outliers), then the learned refinement where there is one (it
// was trained on the fused output), then the mean with SGBM where the two agree, then upsampling to the input
// size; with refine_at_input_size the upsampling comes before the fusion instead (docs/training.md, "Where the
// stages after the network run").
DisparityStages standard_stages(std::shared_ptr<DisparityStage> learned_refinement = nullptr,
                                const std::string& sgbm_preset = "opencv");
// A backend whose output is final at its resolution (SGBM): upsampling only.
DisparityStages upsampling_only_stages();

// The fusion stage's SGBM matcher for a preset (matchers/sgbm_matcher.hpp), and the disparity it gives: on the
// grey views at max_disparity (px, >= 1), NaN where it gives none. Shared with the refinement's trainer so that
// both see the same values.
std::unique_ptr<StereoMatcher> fusion_sgbm_matcher(const std::string& sgbm_preset);
cv::Mat fusion_sgbm_disparity(StereoMatcher& sgbm, const cv::Mat& grey_left, const cv::Mat& grey_right,
                              int max_disparity);

// Runs each enabled stage in order; each one's wall time goes to (*stage_ms)[name].
void run_stages(const DisparityStages& stages, StageFrame& frame, const MatchOptions& options,
                std::map<std::string, double>* stage_ms);

}  // namespace mlg_stereo
