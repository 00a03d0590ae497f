// Enlarging a disparity matched at a reduced scale to the input's size, guided by the full-size left image:
// joint bilateral upsampling (Kopf et al. 2007) that does not blend across depth edges. Each output pixel
// weighs the matched pixels around it by distance and by how alike their grey level (in the matched-size
// view) is to its own (in the full-size view), and averages only the candidates on the surface of the
// best-weighted one, so an edge lands where the image's edge is, not on the matched grid, and a slanted
// surface comes out smooth instead of in steps. OpenCV types only; no libtorch, no ROS.
#pragma once

#include <opencv2/core.hpp>

namespace mlg_stereo {

// The defaults were chosen on the selection set at the launch file's live settings (docs/training.md,
// "Guided upsampling"), among radius 1-2, sigma_space 0.5-1.5, sigma_range 5-20, same_surface_px 0.5-2.
struct GuidedUpsamplingOptions {
  int radius = 2;                // matched px around the nearest matched pixel: (2r+1)^2 candidates, 1..3
  double sigma_space = 1.5;      // matched px
  double sigma_range = 20.0;     // grey levels
  double same_surface_px = 1.0;  // matched px: candidates within this of the best-weighted one are averaged
  // AVX-512 for the single-surface pixels where the CPU has it (the same result to the bit); false: the
  // portable loop everywhere (tests compare the two).
  bool vectorised = true;
};

struct GuidedUpsampling {
  cv::Mat disparity;   // CV_32FC1 of the guide's size, in px of the matched size (NaN where nearest neighbour's is)
  cv::Mat confidence;  // CV_32FC1 of the guide's size, or empty when no confidence was given
};

// disparity: CV_32FC1 (NaN = no estimate); confidence: CV_32FC1 of its size or empty; guide_small: CV_8UC1 of
// its size (the matched left view); guide: CV_8UC1, the full-size left view, at least as large.
// Throws std::invalid_argument naming the argument that is wrong.
GuidedUpsampling guided_upsample(const cv::Mat& disparity, const cv::Mat& confidence, const cv::Mat& guide_small,
                                 const cv::Mat& guide, const GuidedUpsamplingOptions& options = {});

}  // namespace mlg_stereo
