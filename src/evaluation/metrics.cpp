#include "mlg_stereo/evaluation/metrics.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace mlg_stereo {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string shape_of(const torch::Tensor& t) {
  std::ostringstream s;
  s << t.sizes();
  return s.str();
}

void check_same_layout(const torch::Tensor& reference, const torch::Tensor& other, const char* what) {
  const bool same = reference.numel() == other.numel() && reference.dim() >= 2 && other.dim() >= 2 &&
                    reference.size(-1) == other.size(-1) && reference.size(-2) == other.size(-2);
  if (!same)
    throw std::invalid_argument(std::string("compute_metrics: ") + what + " has shape " + shape_of(other) +
                                ", ground truth has " + shape_of(reference));
}

// Flattened double copy on the ground truth's device.
torch::Tensor flat(const torch::Tensor& t, const torch::Tensor& like) {
  return t.reshape(-1).to(like.device(), torch::kDouble);
}

int64_t count(const torch::Tensor& mask) { return mask.sum().item<int64_t>(); }

double percent(int64_t part, int64_t whole) {
  return whole > 0 ? 100.0 * static_cast<double>(part) / static_cast<double>(whole) : kNaN;
}

// Mean of the non-NaN values.
double nan_mean(const std::vector<double>& values) {
  double sum = 0.0;
  int64_t n = 0;
  for (double v : values) {
    if (std::isnan(v)) continue;
    sum += v;
    ++n;
  }
  return n > 0 ? sum / static_cast<double>(n) : kNaN;
}

}  // namespace

DisparityErrorCounts& DisparityErrorCounts::operator+=(const DisparityErrorCounts& o) {
  evaluated += o.evaluated;
  predicted += o.predicted;
  abs_error_sum += o.abs_error_sum;
  bad_0_5 += o.bad_0_5;
  bad_1 += o.bad_1;
  bad_2 += o.bad_2;
  bad_3 += o.bad_3;
  d1 += o.d1;
  return *this;
}

DisparityErrorCounts count_disparity_errors(const torch::Tensor& prediction, const torch::Tensor& ground_truth,
                                            const torch::Tensor& valid_mask, const torch::Tensor& prediction_mask) {
  check_same_layout(ground_truth, prediction, "prediction");
  if (valid_mask.defined()) check_same_layout(ground_truth, valid_mask, "valid_mask");
  if (prediction_mask.defined()) check_same_layout(ground_truth, prediction_mask, "prediction_mask");
  torch::NoGradGuard no_grad;

  const auto gt = flat(ground_truth, ground_truth);  // [N]
  const auto pred = flat(prediction, ground_truth);
  auto evaluated = torch::isfinite(gt);
  if (valid_mask.defined()) evaluated = evaluated & (flat(valid_mask, ground_truth) != 0.0);
  auto predicted = evaluated & torch::isfinite(pred);
  if (prediction_mask.defined()) predicted = predicted & (flat(prediction_mask, ground_truth) != 0.0);

  const auto error = (pred - gt).abs().masked_select(predicted);  // [P]
  const auto gt_predicted = gt.masked_select(predicted);
  DisparityErrorCounts c;
  c.evaluated = count(evaluated);
  c.predicted = error.numel();
  c.abs_error_sum = error.sum().item<double>();
  c.bad_0_5 = count(error > 0.5);
  c.bad_1 = count(error > 1.0);
  c.bad_2 = count(error > 2.0);
  c.bad_3 = count(error > 3.0);
  c.d1 = count((error > 3.0) & (error > 0.05 * gt_predicted.abs()));
  return c;
}

DisparityMetrics finalize_metrics(const DisparityErrorCounts& c, bool holes_are_errors) {
  const int64_t holes = c.evaluated - c.predicted;
  const int64_t bad_extra = holes_are_errors ? holes : 0;
  const int64_t denominator = holes_are_errors ? c.evaluated : c.predicted;
  DisparityMetrics m;
  m.evaluated_pixels = c.evaluated;
  m.density = c.evaluated > 0 ? static_cast<double>(c.predicted) / static_cast<double>(c.evaluated) : kNaN;
  m.epe = c.predicted > 0 ? c.abs_error_sum / static_cast<double>(c.predicted) : kNaN;
  m.bad_0_5 = percent(c.bad_0_5 + bad_extra, denominator);
  m.bad_1 = percent(c.bad_1 + bad_extra, denominator);
  m.bad_2 = percent(c.bad_2 + bad_extra, denominator);
  m.bad_3 = percent(c.bad_3 + bad_extra, denominator);
  m.d1 = percent(c.d1 + bad_extra, denominator);
  return m;
}

DisparityMetrics compute_metrics(const torch::Tensor& prediction, const torch::Tensor& ground_truth,
                                 const torch::Tensor& valid_mask, bool holes_are_errors,
                                 const torch::Tensor& prediction_mask) {
  return finalize_metrics(count_disparity_errors(prediction, ground_truth, valid_mask, prediction_mask),
                          holes_are_errors);
}

DisparityMetrics MetricsAccumulator::add(const torch::Tensor& prediction, const torch::Tensor& ground_truth,
                                         const torch::Tensor& valid_mask, const torch::Tensor& prediction_mask) {
  return add(count_disparity_errors(prediction, ground_truth, valid_mask, prediction_mask));
}

DisparityMetrics MetricsAccumulator::add(const DisparityErrorCounts& pair_counts) {
  total_ += pair_counts;
  per_pair_.push_back(finalize_metrics(pair_counts, holes_are_errors_));
  return per_pair_.back();
}

DisparityMetrics MetricsAccumulator::pixel_weighted() const { return finalize_metrics(total_, holes_are_errors_); }

DisparityMetrics MetricsAccumulator::mean_per_pair() const {
  const auto mean_of = [this](double DisparityMetrics::*field) {
    std::vector<double> values;
    for (const auto& m : per_pair_) values.push_back(m.*field);
    return nan_mean(values);
  };
  DisparityMetrics m;
  m.epe = mean_of(&DisparityMetrics::epe);
  m.bad_0_5 = mean_of(&DisparityMetrics::bad_0_5);
  m.bad_1 = mean_of(&DisparityMetrics::bad_1);
  m.bad_2 = mean_of(&DisparityMetrics::bad_2);
  m.bad_3 = mean_of(&DisparityMetrics::bad_3);
  m.d1 = mean_of(&DisparityMetrics::d1);
  m.density = mean_of(&DisparityMetrics::density);
  m.evaluated_pixels = total_.evaluated;
  return m;
}

}  // namespace mlg_stereo
