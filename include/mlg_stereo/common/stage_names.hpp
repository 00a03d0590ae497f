// The names of the stages after matching (matchers/disparity_stages.hpp), one spelling for every reader:
// bench, the node's diagnostics, eval. Here, free of OpenCV, so that builds without it name them alike.
#pragma once

namespace mlg_stereo {

constexpr const char* kBandRefinementStage = "band_refinement";
constexpr const char* kSgbmFusionStage = "sgbm_fusion";
constexpr const char* kLearnedRefinementStage = "learned_refinement";
constexpr const char* kSgbmAveragingStage = "sgbm_averaging";
constexpr const char* kUpsamplingStage = "upsampling_to_input";

}  // namespace mlg_stereo
