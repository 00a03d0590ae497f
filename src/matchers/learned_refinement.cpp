#include "mlg_stereo/matchers/learned_refinement.hpp"

#include <cstring>
#include <stdexcept>
#include <string>

namespace mlg_stereo {
namespace {

void check(const cv::Mat& grey_left, const cv::Mat& grey_right, const cv::Mat& disparity, const cv::Mat& sgbm) {
  if (grey_left.type() != CV_8UC1 || grey_right.type() != CV_8UC1 || grey_left.size() != grey_right.size()) {
    throw std::invalid_argument("learned refinement: left and right must be CV_8UC1 of one size");
  }
  if (disparity.type() != CV_32FC1 || disparity.size() != grey_left.size()) {
    throw std::invalid_argument("learned refinement: disparity must be CV_32FC1 of the images' size " +
                                std::to_string(grey_left.cols) + "x" + std::to_string(grey_left.rows));
  }
  if (!sgbm.empty() && (sgbm.type() != CV_32FC1 || sgbm.size() != grey_left.size())) {
    throw std::invalid_argument("learned refinement: sgbm must be empty or CV_32FC1 of the images' size " +
                                std::to_string(grey_left.cols) + "x" + std::to_string(grey_left.rows));
  }
}

class LearnedRefinementStage : public DisparityStage {
 public:
  explicit LearnedRefinementStage(FullResolutionRefinement refinement) : refinement_(std::move(refinement)) {}
  std::string name() const override { return kLearnedRefinementStage; }
  bool enabled(const MatchOptions& options) const override { return options.learned_refinement; }
  void apply(StageFrame& frame, const MatchOptions&) override {
    frame.disparity =
        apply_learned_refinement(refinement_, frame.grey_left, frame.grey_right, frame.disparity, frame.sgbm);
  }

 private:
  FullResolutionRefinement refinement_;
};

}  // namespace

std::shared_ptr<DisparityStage> learned_refinement_stage(FullResolutionRefinement refinement) {
  if (!refinement) return nullptr;
  return std::make_shared<LearnedRefinementStage>(std::move(refinement));
}

torch::Tensor unit_grey_tensor(const cv::Mat& grey) {
  cv::Mat f;
  grey.convertTo(f, CV_32F, 1.0 / 255.0);
  return torch::from_blob(f.data, {1, 1, f.rows, f.cols}, torch::kFloat32).clone();
}

torch::Tensor disparity_tensor(const cv::Mat& disparity) {
  const cv::Mat dense = disparity.isContinuous() ? disparity : disparity.clone();
  return torch::from_blob(dense.data, {1, 1, dense.rows, dense.cols}, torch::kFloat32).clone();
}

torch::Tensor finite_or_zero(const torch::Tensor& disparity) {
  return torch::where(torch::isfinite(disparity), disparity, torch::zeros_like(disparity));
}

cv::Mat apply_learned_refinement(FullResolutionRefinement& refinement, const cv::Mat& grey_left,
                                 const cv::Mat& grey_right, const cv::Mat& disparity, const cv::Mat& sgbm) {
  check(grey_left, grey_right, disparity, sgbm);
  const auto parameters = refinement->parameters();
  const auto device = parameters.empty() ? torch::Device(torch::kCPU) : parameters.front().device();
  torch::InferenceMode guard;
  const auto d = disparity_tensor(disparity);  // 1 x 1 x H x W
  const auto known = torch::isfinite(d);
  const auto start = finite_or_zero(d).to(device);
  const bool with_sgbm = refinement->options().sgbm_input && !sgbm.empty();
  auto refined = refinement->forward(unit_grey_tensor(grey_left).to(device), unit_grey_tensor(grey_right).to(device),
                                     start, with_sgbm ? disparity_tensor(sgbm).to(device) : torch::Tensor());
  refined = torch::where(known, refined.to(torch::kCPU), d).contiguous();
  cv::Mat out(disparity.rows, disparity.cols, CV_32FC1);
  std::memcpy(out.data, refined.data_ptr<float>(), sizeof(float) * static_cast<size_t>(refined.numel()));
  return out;
}

}  // namespace mlg_stereo
