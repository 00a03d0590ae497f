#include "mlg_stereo/training/distillation.hpp"

#include "mlg_stereo/weights/state_dict.hpp"

namespace mlg_stereo {
namespace {

// The leading block of `from` that has `into`'s shape, or undefined when it does not fit.
torch::Tensor leading_block(const torch::Tensor& from, const torch::Tensor& into) {
  if (from.dim() != into.dim()) return {};
  torch::Tensor block = from;
  for (int64_t d = 0; d < into.dim(); ++d) {
    if (into.size(d) > from.size(d)) return {};
    block = block.narrow(d, 0, into.size(d));
  }
  return block;
}

}  // namespace

WeightTransfer copy_overlapping_weights(MlgStereo& target, const MlgStereo& source) {
  const auto from = state_dict(*source);
  WeightTransfer report;
  torch::NoGradGuard no_grad;
  for (auto& [name, tensor] : state_dict(*target)) {
    const auto it = from.find(name);
    const auto block = it == from.end() ? torch::Tensor() : leading_block(it->second, tensor);
    if (!block.defined()) {
      ++report.kept;
      continue;
    }
    tensor.copy_(block);
    ++(block.sizes() == it->second.sizes() ? report.copied : report.sliced);
  }
  return report;
}

TeacherTarget teacher_target(MlgStereo& teacher, const torch::Tensor& left, const torch::Tensor& right,
                             int64_t iterations, int64_t max_disparity) {
  torch::NoGradGuard no_grad;
  teacher->eval();
  auto d = teacher->forward(left, right, RunSettings{iterations, max_disparity, false}).disparity;  // B x 1 x H x W
  const auto valid = torch::isfinite(d) & (d >= 0) & (d < static_cast<double>(max_disparity));
  d = torch::where(valid, d, torch::zeros_like(d));
  return {d, valid.to(torch::kFloat32)};
}

}  // namespace mlg_stereo
