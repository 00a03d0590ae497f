#include "mlg_stereo/training/sequence_loss.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mlg_stereo {
namespace {

void require_same_shape(const torch::Tensor& a, const torch::Tensor& gt, const char* what) {
  if (!a.defined() || a.sizes() != gt.sizes()) {
    std::ostringstream msg;
    msg << "sequence_loss: " << what << " has shape " << (a.defined() ? a.sizes() : c10::IntArrayRef{})
        << ", ground truth " << gt.sizes();
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace

double iteration_weight(int64_t n, int64_t count, const SequenceLossOptions& o) {
  if (count <= 1) return 1.0;
  const double gamma = o.literal_gamma ? o.gamma : std::pow(o.gamma, 15.0 / static_cast<double>(count - 1));
  return std::pow(gamma, static_cast<double>(count - 1 - n));
}

SequenceLoss sequence_loss(const torch::Tensor& initial, const std::vector<torch::Tensor>& iterations,
                           const torch::Tensor& ground_truth, const torch::Tensor& valid,
                           const SequenceLossOptions& options) {
  if (iterations.empty()) throw std::invalid_argument("sequence_loss: no iteration outputs");
  require_same_shape(initial, ground_truth, "the initial disparity");
  require_same_shape(valid, ground_truth, "the valid mask");
  for (const auto& d : iterations) require_same_shape(d, ground_truth, "an iteration's disparity");

  // NaN ground truth compares false, so it is masked too.
  const auto mask = (valid >= 0.5) & (ground_truth.abs() < options.max_disparity);
  SequenceLoss out;
  out.valid_pixels = mask.sum().item<int64_t>();
  const auto zero = torch::zeros({}, ground_truth.options().dtype(torch::kFloat));
  if (out.valid_pixels == 0) {
    out.total = out.initial = out.iterative = out.epe = zero;
    return out;
  }
  const auto gt = ground_truth.masked_select(mask).to(torch::kFloat);
  auto pick = [&](const torch::Tensor& d) { return d.masked_select(mask).to(torch::kFloat); };

  auto initial_loss = torch::smooth_l1_loss(pick(initial), gt);  // beta 1, mean
  auto iterative_loss = zero;
  const auto count = static_cast<int64_t>(iterations.size());
  for (int64_t n = 0; n < count; ++n) {
    iterative_loss = iterative_loss + iteration_weight(n, count, options) * (pick(iterations[n]) - gt).abs().mean();
  }
  out.total = initial_loss + iterative_loss;
  out.initial = initial_loss.detach();
  out.iterative = iterative_loss.detach();
  out.epe = (pick(iterations.back()).detach() - gt).abs().mean();
  return out;
}

}  // namespace mlg_stereo
