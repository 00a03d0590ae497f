// Disparity error metrics (Middlebury and KITTI conventions). libtorch only.
//
// Pixels evaluated: valid_mask != 0 and finite ground truth. Among them a hole is a pixel without a
// prediction: a non-finite predicted value, or prediction_mask == 0 when a prediction mask is given.
//  - density: fraction of evaluated pixels with a prediction.
//  - epe: mean |prediction - gt| over predicted (non-hole) pixels; holes cannot enter a mean error.
//  - bad_x: percentage with error > x px. With holes_are_errors (Middlebury's convention) holes count as
//    bad and the denominator is every evaluated pixel; without it, the percentage is over predicted pixels.
//  - d1 (KITTI): percentage with error > 3 px and > 5 % of |gt|, same hole rule as bad_x.
// A metric with an empty denominator is NaN.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/torch.h>

namespace mlg_stereo {

struct DisparityMetrics {
  double epe = 0;
  double bad_0_5 = 0, bad_1 = 0, bad_2 = 0, bad_3 = 0;  // percent
  double d1 = 0;                                        // percent
  double density = 0;                                   // fraction in [0, 1]
  int64_t evaluated_pixels = 0;
};

// Raw sums for one or more pairs; finalising them gives pixel-weighted metrics. The bad counts cover
// predicted pixels only, so either hole convention can be applied afterwards.
struct DisparityErrorCounts {
  int64_t evaluated = 0;
  int64_t predicted = 0;
  double abs_error_sum = 0;
  int64_t bad_0_5 = 0, bad_1 = 0, bad_2 = 0, bad_3 = 0, d1 = 0;

  DisparityErrorCounts& operator+=(const DisparityErrorCounts& other);
};

// prediction, ground_truth, valid_mask (and prediction_mask when defined): equal element counts and equal
// last two sizes, e.g. [H, W], [1, H, W] or [1, 1, H, W]; any dtype, any device. valid_mask undefined means
// every pixel with finite ground truth. Throws std::invalid_argument naming the shapes when they differ.
DisparityErrorCounts count_disparity_errors(const torch::Tensor& prediction, const torch::Tensor& ground_truth,
                                            const torch::Tensor& valid_mask,
                                            const torch::Tensor& prediction_mask = {});

DisparityMetrics finalize_metrics(const DisparityErrorCounts& counts, bool holes_are_errors = true);

DisparityMetrics compute_metrics(const torch::Tensor& prediction, const torch::Tensor& ground_truth,
                                 const torch::Tensor& valid_mask, bool holes_are_errors = true,
                                 const torch::Tensor& prediction_mask = {});

// Metrics over a set of pairs, both ways they are reported: each metric averaged over pairs (every pair
// weighs the same; pairs where a metric is NaN are left out of that metric's mean; evaluated_pixels is the
// total), and pixel-weighted (the counts of all pairs pooled).
class MetricsAccumulator {
 public:
  explicit MetricsAccumulator(bool holes_are_errors = true) : holes_are_errors_(holes_are_errors) {}

  // Returns the pair's own metrics.
  DisparityMetrics add(const torch::Tensor& prediction, const torch::Tensor& ground_truth,
                       const torch::Tensor& valid_mask, const torch::Tensor& prediction_mask = {});
  DisparityMetrics add(const DisparityErrorCounts& pair_counts);

  DisparityMetrics mean_per_pair() const;
  DisparityMetrics pixel_weighted() const;
  int64_t pairs() const { return static_cast<int64_t>(per_pair_.size()); }

 private:
  bool holes_are_errors_;
  DisparityErrorCounts total_;
  std::vector<DisparityMetrics> per_pair_;
};

}  // namespace mlg_stereo
