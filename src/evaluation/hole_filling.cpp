#include "mlg_stereo/evaluation/hole_filling.hpp"

#include <algorithm>
#include <cmath>

namespace mlg_stereo {
namespace {

void fill_row(float* row, int width) {
  int first = -1, last = -1;
  for (int x = 0; x < width; ++x) {
    if (!std::isfinite(row[x])) continue;
    if (last >= 0 && x - last > 1) {
      const float background = std::min(row[last], row[x]);
      std::fill(row + last + 1, row + x, background);
    }
    if (first < 0) first = x;
    last = x;
  }
  if (first < 0) return;
  std::fill(row, row + first, row[first]);
  std::fill(row + last + 1, row + width, row[last]);
}

void fill_column_ends(float* disparity, int width, int height, int x) {
  int first = -1, last = -1;
  for (int y = 0; y < height; ++y) {
    if (!std::isfinite(disparity[static_cast<int64_t>(y) * width + x])) continue;
    if (first < 0) first = y;
    last = y;
  }
  if (first < 0) return;
  for (int y = 0; y < first; ++y) disparity[static_cast<int64_t>(y) * width + x] = disparity[static_cast<int64_t>(first) * width + x];
  for (int y = last + 1; y < height; ++y) disparity[static_cast<int64_t>(y) * width + x] = disparity[static_cast<int64_t>(last) * width + x];
}

}  // namespace

void fill_holes_from_background(float* disparity, int width, int height, bool extrapolate_columns) {
  for (int y = 0; y < height; ++y) fill_row(disparity + static_cast<int64_t>(y) * width, width);
  if (!extrapolate_columns) return;
  for (int x = 0; x < width; ++x) fill_column_ends(disparity, width, height, x);
}

void fill_holes_from(float* disparity, const float* fallback, int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    if (!std::isfinite(disparity[i])) disparity[i] = fallback[i];
  }
}

}  // namespace mlg_stereo
