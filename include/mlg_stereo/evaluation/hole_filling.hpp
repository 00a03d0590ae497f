// The dense baselines that evaluation puts beside a sparse matcher (SGBM): its holes filled by the KITTI
// devkit's background interpolation, or by another backend's estimate. Plain float buffers (row major,
// NaN = hole), so that both cv::Mat and tensors use them; no OpenCV, no libtorch.
#pragma once

#include <cstdint>

namespace mlg_stereo {

// KITTI devkit's interpolateBackground: in each row a run of holes between two estimates takes the smaller
// of the two (the background, so that no foreground bleeds into it); holes at a row's ends take the row's
// nearest estimate; then (extrapolate_columns) each column's holes above its first and below its last
// estimate take that estimate. Rows (columns) without any estimate stay as they are.
void fill_holes_from_background(float* disparity, int width, int height, bool extrapolate_columns = true);

// disparity where it is finite, fallback elsewhere (n values each).
void fill_holes_from(float* disparity, const float* fallback, int64_t n);

}  // namespace mlg_stereo
