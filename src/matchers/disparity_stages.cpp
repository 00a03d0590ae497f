#include "mlg_stereo/matchers/disparity_stages.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/matchers/guided_refinement.hpp"
#include "mlg_stereo/matchers/guided_upsampling.hpp"
#include "mlg_stereo/matchers/sgbm_fusion.hpp"
#include "mlg_stereo/matchers/sgbm_matcher.hpp"

namespace mlg_stereo {

const CensusViews& frame_census(StageFrame& frame) {
  auto& c = frame.census;
  const auto same = [](const cv::Mat& a, const cv::Mat& b) {
    return a.data == b.data && a.size() == b.size() && a.step == b.step && a.type() == b.type();
  };
  if (!c.views || !same(c.left, frame.grey_left) || !same(c.right, frame.grey_right)) {
    c.views = std::make_shared<const CensusViews>(census_views(frame.grey_left, frame.grey_right));
    c.left = frame.grey_left;
    c.right = frame.grey_right;
  }
  return *c.views;
}

namespace {

class BandRefinementStage : public DisparityStage {
 public:
  std::string name() const override { return kBandRefinementStage; }
  bool enabled(const MatchOptions& options) const override { return options.refinement_radius > 0; }
  void apply(StageFrame& frame, const MatchOptions& options) override {
    GuidedRefinementOptions refine;
    refine.radius = options.refinement_radius;
    frame.disparity =
        refine_in_band(frame.grey_left, frame.grey_right, frame.disparity, refine, &frame_census(frame)).disparity;
  }
};

class SgbmFusionStage : public DisparityStage {
 public:
  explicit SgbmFusionStage(std::string preset) : preset_(std::move(preset)) {}
  std::string name() const override { return kSgbmFusionStage; }
  bool enabled(const MatchOptions& options) const override { return options.sgbm_fusion; }
  void apply(StageFrame& frame, const MatchOptions&) override {
    if (!sgbm_) sgbm_ = fusion_sgbm_matcher(preset_);  // made on first use, kept for the next frames
    frame.sgbm = fusion_sgbm_disparity(*sgbm_, frame.grey_left, frame.grey_right, frame.max_disparity);
    frame.disparity =
        fuse_with_sgbm(frame.grey_left, frame.grey_right, frame.disparity, frame.sgbm, {}, &frame_census(frame)).disparity;
  }

 private:
  std::string preset_;
  std::unique_ptr<StereoMatcher> sgbm_;
};

// After the learned refinement, the mean with the fusion's SGBM where the two agree and SGBM matches better;
// options.sgbm_averaging (on in the node's defaults, off on the command line: docs/training.md, "SGBM averaging").
class SgbmAveragingStage : public DisparityStage {
 public:
  static constexpr double kAgreementInputPx = 4.0;
  std::string name() const override { return kSgbmAveragingStage; }
  bool enabled(const MatchOptions& options) const override { return options.sgbm_averaging; }
  void apply(StageFrame& frame, const MatchOptions&) override {
    if (frame.sgbm.empty()) return;  // the fusion did not run at this resolution
    SgbmAveragingOptions o;
    // The limit in the frame's px: the disparity's width against the input's.
    const int input_cols = frame.input_left.empty() ? frame.disparity.cols : frame.input_left.cols;
    o.agreement_px = kAgreementInputPx * frame.disparity.cols / input_cols;
    frame.disparity =
        average_with_sgbm(frame.grey_left, frame.grey_right, frame.disparity, frame.sgbm, o, &frame_census(frame));
  }
};

class UpsamplingStage : public DisparityStage {
 public:
  // keep_right_view: the stages after this one need the right view at the input's size too.
  explicit UpsamplingStage(bool keep_right_view = false) : keep_right_view_(keep_right_view) {}
  std::string name() const override { return kUpsamplingStage; }
  bool enabled(const MatchOptions&) const override { return true; }
  void apply(StageFrame& frame, const MatchOptions& options) override {
    const cv::Size input = frame.input_left.size();
    if (frame.disparity.size() == input) return;
    const double scale_back = static_cast<double>(input.width) / frame.disparity.cols;
    cv::Mat grey_left = to_grey8(frame.input_left);
    if (options.guided_upsampling) {
      GuidedUpsampling up = guided_upsample(frame.disparity, frame.confidence, frame.grey_left, grey_left);
      frame.disparity = up.disparity;
      frame.confidence = up.confidence;
    } else {
      frame.disparity = resized(frame.disparity, input, cv::INTER_NEAREST);
      if (!frame.confidence.empty()) frame.confidence = resized(frame.confidence, input, cv::INTER_NEAREST);
    }
    if (scale_back != 1.0) frame.disparity *= scale_back;  // NaN stays NaN
    frame.max_disparity = static_cast<int>(std::ceil(frame.max_disparity * scale_back));
    frame.grey_left = grey_left;
    frame.sgbm.release();  // at the matched size: a later fusion makes the input's
    frame.grey_right = keep_right_view_ ? to_grey8(frame.input_right) : cv::Mat();  // empty: nothing reads it
  }

 private:
  bool keep_right_view_;
};

// The same upsampling before the fusion and the learned refinement, so that they run at the input's size;
// options.refine_at_input_size.
class EarlyUpsamplingStage : public UpsamplingStage {
 public:
  EarlyUpsamplingStage() : UpsamplingStage(true) {}
  bool enabled(const MatchOptions& options) const override { return options.refine_at_input_size; }
};

std::shared_ptr<DisparityStage> early_upsampling_stage() { return std::make_shared<EarlyUpsamplingStage>(); }

}  // namespace

std::unique_ptr<StereoMatcher> fusion_sgbm_matcher(const std::string& sgbm_preset) {
  MatcherSpec spec;
  spec.backend = "sgbm";
  spec.sgbm_preset = sgbm_preset;
  return create_sgbm_matcher(spec);
}

cv::Mat fusion_sgbm_disparity(StereoMatcher& sgbm, const cv::Mat& grey_left, const cv::Mat& grey_right,
                              int max_disparity) {
  MatchOptions range;
  range.max_disparity = std::max(1, max_disparity);
  return sgbm.match(grey_left, grey_right, range).disparity;
}

std::shared_ptr<DisparityStage> band_refinement_stage() { return std::make_shared<BandRefinementStage>(); }
std::shared_ptr<DisparityStage> sgbm_fusion_stage(const std::string& sgbm_preset) {
  return std::make_shared<SgbmFusionStage>(sgbm_preset);
}
std::shared_ptr<DisparityStage> upsampling_stage() { return std::make_shared<UpsamplingStage>(); }

DisparityStages standard_stages(std::shared_ptr<DisparityStage> learned_refinement, const std::string& sgbm_preset) {
  DisparityStages stages{band_refinement_stage(), early_upsampling_stage(), sgbm_fusion_stage(sgbm_preset)};
  if (learned_refinement) stages.push_back(std::move(learned_refinement));
  stages.push_back(std::make_shared<SgbmAveragingStage>());
  stages.push_back(upsampling_stage());  // a no-op where the early one ran
  return stages;
}

DisparityStages upsampling_only_stages() { return {upsampling_stage()}; }

void run_stages(const DisparityStages& stages, StageFrame& frame, const MatchOptions& options,
                std::map<std::string, double>* stage_ms) {
  for (const auto& stage : stages) {
    if (!stage->enabled(options)) continue;
    const auto start = std::chrono::steady_clock::now();
    stage->apply(frame, options);
    if (stage_ms) {
      (*stage_ms)[stage->name()] +=  // a stage listed twice (upsampling) adds up
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }
  }
}

const DisparityStages& StereoMatcher::stages() const {
  static const DisparityStages upsampling = upsampling_only_stages();  // stateless: one for all
  return upsampling;
}

bool StereoMatcher::has_learned_refinement() const {
  const auto& list = stages();
  return std::any_of(list.begin(), list.end(),
                     [](const auto& stage) { return stage->name() == kLearnedRefinementStage; });
}

}  // namespace mlg_stereo
