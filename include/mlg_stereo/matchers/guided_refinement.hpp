// Full-resolution refinement of a dense disparity estimate by semi-global matching in a narrow band around
// it: the network says roughly where each pixel matches, a census cost at the image's own resolution says
// precisely where, and SGM's smoothness terms keep the choice consistent along eight paths. Pixels whose
// best match is not distinct, or lies on the band's edge (the estimate is further off than the band), keep
// the estimate, so the result stays dense. OpenCV types only; no libtorch, no ROS.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "mlg_stereo/common/setting_ranges.hpp"

namespace mlg_stereo {

struct GuidedRefinementOptions {
  // Band: from the smallest to the largest estimate within `window` px of the pixel, widened by `radius` px
  // on both sides (integer disparities, at most 48 labels); radius 0 switches refinement off.
  int radius = ranges::kDefaultRefinementRadius;
  int window = 4;       // 0: the pixel's own estimate only
  int max_spread = 16;  // labels the window's extent may add to the band, 0..32 (bounds the lanes: speed)
  int p1 = 14;          // SGM penalty for a 1 px change between neighbours (census cost units, 0..48)
  int p2 = 90;          // SGM penalty for a larger change (above any cost: jumps need a run of evidence), <= 200
  double uniqueness = 0.05;  // accept when the best cost beats any cost outside its +-1 px by this fraction
};

struct GuidedRefinement {
  cv::Mat disparity;  // CV_32FC1, refined where `refined` is 255, the estimate elsewhere (NaN stays NaN)
  cv::Mat refined;    // CV_8UC1, 255 where the band's match replaced the estimate
  int64_t refined_pixels = 0;
};

// The 7x7 census (detail::census_7x7) of both views of a pair: the band refinement, the SGBM fusion and the
// averaging all match the same two views, so a frame computes it once and hands it to each.
struct CensusViews {
  std::vector<uint64_t> left, right;
  int width = 0, height = 0;
};
CensusViews census_views(const cv::Mat& left, const cv::Mat& right);
// What a stage matches with: `census` when given (std::invalid_argument naming `caller` unless it is of the
// views' size), else the views' own census, made into `own`.
const CensusViews& census_or_own(const char* caller, const cv::Mat& left, const cv::Mat& right,
                                 const CensusViews* census, CensusViews& own);

// left, right: CV_8UC1 grey, same size; estimate: CV_32FC1 of that size in px (NaN = no estimate, left as
// is); census: the views' census_views(), or null to compute it here (the same result). Throws
// std::invalid_argument naming the argument that is wrong.
GuidedRefinement refine_in_band(const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate,
                                const GuidedRefinementOptions& options, const CensusViews* census = nullptr);

namespace detail {

// 7x7 census (48 bits: each neighbour darker than the centre), borders clamped. CV_8UC1 -> one word a pixel.
std::vector<uint64_t> census_7x7(const cv::Mat& grey);

// Each pixel's band of integer disparities low .. low + count - 1 (count 0: no estimate; the pixel ends every
// path through it), in `lanes` (16, 32 or 48) lanes a pixel.
struct Band {
  std::vector<int> low, count;
  int lanes = 16;
};
Band band_around(const cv::Mat& estimate, const GuidedRefinementOptions& options);

// The band's aggregated SGM cost S[(y * W + x) * lanes + k] for the disparity low + k, k < count (0 beyond):
// what refine_in_band chooses from; exposed so that tests compare it with a brute-force SGM.
std::vector<uint16_t> band_sgm_costs(const std::vector<uint64_t>& census_left,
                                     const std::vector<uint64_t>& census_right, const Band& band, int width,
                                     int height, const GuidedRefinementOptions& options);

}  // namespace detail
}  // namespace mlg_stereo
