// Quality of a disparity map without ground truth, for real pairs nobody labelled. libtorch only.
//  - photometric error: mean |L(x, y) - R(x - d, y)| in grey levels (0..255), R linearly interpolated along the
//    row, over the pixels whose x - d lies inside the right image. Holes are first filled from the row's
//    nearest estimates on either side, taking the smaller (background) disparity, as the KITTI devkit
//    interpolates sparse results, so a backend cannot lower its error by leaving hard pixels empty.
//  - left-right consistency: percentage of all left pixels whose disparity agrees within `tolerance` px with
//    the right view's disparity at x - d (nearest pixel); holes in either map count as inconsistent.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace mlg_stereo {

struct PhotometricMetrics {
  double photometric_error = 0;  // grey levels; NaN when no pixel lands inside the right image
  double lr_consistency = 0;     // percent
  double density = 0;            // fraction of left pixels with an estimate before filling
  int64_t pixels = 0;
};

// [H, W] float, NaN = no estimate. Rows without any estimate stay NaN.
torch::Tensor fill_holes_with_background(const torch::Tensor& disparity);

// left_grey, right_grey: [H, W] 0..255; disparity (left view), right_disparity (right view, x_r + d = x_l):
// [H, W] px with NaN holes. Throws std::invalid_argument when the sizes differ.
PhotometricMetrics photometric_metrics(const torch::Tensor& left_grey, const torch::Tensor& right_grey,
                                       const torch::Tensor& disparity, const torch::Tensor& right_disparity,
                                       double tolerance = 1.0);

}  // namespace mlg_stereo
