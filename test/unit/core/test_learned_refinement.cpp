// The learned refinement as the mlg backend's last stage: on OpenCV images it adds the network's residual and
// keeps NaN, and a model file that carries one runs it unless MatchOptions::learned_refinement is off.
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/matchers/disparity_stages.hpp"
#include "mlg_stereo/matchers/frame_pipeline.hpp"
#include "mlg_stereo/matchers/learned_refinement.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "synthetic_pairs.hpp"
#include "../test_support.hpp"

namespace mlg_stereo {
namespace {

// A refinement whose residual is exactly `px` everywhere: last layer zero, its bias tanh^-1(px / 4).
FullResolutionRefinement constant_refinement(double px) {
  FullResolutionRefinementOptions options;
  options.channels = 8;
  FullResolutionRefinement net(options);
  torch::NoGradGuard no_grad;
  for (auto& p : net->named_parameters()) {
    if (p.key() == "out.weight") p.value().zero_();
    if (p.key() == "out.bias") p.value().fill_(std::atanh(px / options.max_residual));
  }
  net->eval();
  return net;
}

TEST(LearnedRefinement, AddsTheResidualAndKeepsUnknownPixels) {
  cv::Mat left, right;
  test::make_shifted_pair(50, 30, 3, CV_8UC1, left, right);
  cv::Mat disparity(30, 50, CV_32FC1, cv::Scalar(3.0f));
  disparity.at<float>(4, 7) = std::nanf("");
  auto net = constant_refinement(0.75);
  const cv::Mat out = apply_learned_refinement(net, left, right, disparity);
  ASSERT_EQ(out.size(), disparity.size());
  EXPECT_TRUE(std::isnan(out.at<float>(4, 7)));
  EXPECT_NEAR(out.at<float>(0, 0), 3.75, 1e-5);
  EXPECT_NEAR(out.at<float>(29, 49), 3.75, 1e-5);
  EXPECT_THROW(apply_learned_refinement(net, left, right, cv::Mat(30, 49, CV_32FC1)), std::invalid_argument);
  EXPECT_THROW(apply_learned_refinement(net, left, cv::Mat(30, 50, CV_8UC3), disparity), std::invalid_argument);
}

// The inputs the stage and its trainer share: values by hand, a region of a larger image (not continuous) read
// row by row, NaN kept by disparity_tensor and zeroed by finite_or_zero.
TEST(LearnedRefinement, InputTensorsFromOpenCvImages) {
  cv::Mat grey(4, 6, CV_8UC1);
  for (size_t i = 0; i < grey.total(); ++i) grey.data[i] = static_cast<uchar>(10 * i);
  const auto g = unit_grey_tensor(grey(cv::Rect(1, 1, 3, 2)));
  ASSERT_EQ(g.sizes(), (std::vector<int64_t>{1, 1, 2, 3}));
  EXPECT_FLOAT_EQ(g[0][0][0][0].item<float>(), 70.0f / 255.0f);
  EXPECT_FLOAT_EQ(g[0][0][1][2].item<float>(), 150.0f / 255.0f);
  cv::Mat disparity(3, 5, CV_32FC1, cv::Scalar(2.5f));
  disparity.at<float>(2, 3) = std::nanf("");
  const auto d = disparity_tensor(disparity(cv::Rect(2, 1, 3, 2)));
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{1, 1, 2, 3}));
  EXPECT_TRUE(std::isnan(d[0][0][1][1].item<float>()));
  EXPECT_FLOAT_EQ(d[0][0][0][0].item<float>(), 2.5f);
  const auto z = finite_or_zero(d);
  EXPECT_EQ(z[0][0][1][1].item<float>(), 0.0f);
  EXPECT_EQ(torch::isfinite(z).all().item<bool>(), true);
  EXPECT_FLOAT_EQ(z.sum().item<float>(), 5 * 2.5f);
}

// The SGBM fusion keeps its SGBM disparity in the frame (the learned refinement's input), the one
// fusion_sgbm_disparity gives, and the refinement that takes it reads it there.
class SgbmRecorder : public DisparityStage {
 public:
  std::string name() const override { return kLearnedRefinementStage; }
  bool enabled(const MatchOptions&) const override { return true; }
  void apply(StageFrame& frame, const MatchOptions&) override { seen = frame.sgbm.clone(); }
  cv::Mat seen;
};

TEST(LearnedRefinement, ReadsTheFusionsSgbmDisparity) {
  cv::Mat left, right;
  test::make_shifted_pair(96, 48, 5, CV_8UC1, left, right);
  auto recorder = std::make_shared<SgbmRecorder>();
  StageFrame frame;
  frame.grey_left = frame.input_left = left;
  frame.grey_right = frame.input_right = right;
  frame.disparity = cv::Mat(48, 96, CV_32FC1, cv::Scalar(4.0f));
  frame.max_disparity = 16;
  MatchOptions options;
  options.refinement_radius = 0;
  run_stages(standard_stages(recorder), frame, options, nullptr);
  MatcherSpec spec;
  spec.backend = "sgbm";
  spec.sgbm_preset = "opencv";
  const cv::Mat expected = fusion_sgbm_disparity(*create_matcher(spec), left, right, 16);
  ASSERT_EQ(recorder->seen.size(), expected.size());
  cv::Mat answered = (expected == expected);
  ASSERT_GT(cv::countNonZero(answered), 96 * 48 / 2);
  EXPECT_EQ(cv::countNonZero(answered != (recorder->seen == recorder->seen)), 0);
  EXPECT_EQ(cv::norm(recorder->seen, expected, cv::NORM_INF, answered), 0.0);
  EXPECT_NEAR(cv::mean(expected, answered)[0], 5.0, 0.5);  // the pair's shift

  FullResolutionRefinementOptions o;
  o.channels = 8;
  o.sgbm_input = true;
  torch::manual_seed(2);
  FullResolutionRefinement net(o);
  net->eval();
  const cv::Mat with = apply_learned_refinement(net, left, right, frame.disparity, expected);
  const cv::Mat without = apply_learned_refinement(net, left, right, frame.disparity);
  EXPECT_GT(cv::norm(with, without, cv::NORM_INF), 1e-4);
  const cv::Mat none(expected.size(), CV_32FC1, cv::Scalar(std::nanf("")));
  EXPECT_LT(cv::norm(apply_learned_refinement(net, left, right, frame.disparity, none), without, cv::NORM_INF), 1e-5);
  EXPECT_THROW(apply_learned_refinement(net, left, right, frame.disparity, cv::Mat(48, 95, CV_32FC1)),
               std::invalid_argument);
}

TEST(LearnedRefinement, RunsInTheMlgBackendUnlessSwitchedOff) {
  const test::ScratchDir dir;
  auto model = create_model(load_builtin_config("tiny"), 3);
  save_model(dir.file("refined.safetensors"), model, {}, constant_refinement(1.0));
  save_model(dir.file("plain.safetensors"), model);
  MatcherSpec spec;
  spec.model = dir.file("refined.safetensors");
  spec.num_threads = 2;
  spec.precision = "fp32";
  const auto matcher = create_matcher(spec);
  EXPECT_TRUE(matcher->has_learned_refinement());
  spec.model = dir.file("plain.safetensors");
  EXPECT_FALSE(create_matcher(spec)->has_learned_refinement());
  cv::Mat left, right;
  test::make_shifted_pair(96, 64, 4, CV_8UC1, left, right);
  MatchOptions options;
  options.iterations = 2;
  options.max_disparity = 32;
  const cv::Mat with = match_frame(*matcher, left, right, options).match.result.disparity;
  options.learned_refinement = false;
  const cv::Mat without = match_frame(*matcher, left, right, options).match.result.disparity;
  cv::Mat finite = (without == without);  // NaN != NaN
  ASSERT_GT(cv::countNonZero(finite), 0);
  double lo = 0, hi = 0;
  cv::minMaxLoc(cv::Mat(with - without), &lo, &hi, nullptr, nullptr, finite);
  EXPECT_NEAR(lo, 1.0, 1e-4);
  EXPECT_NEAR(hi, 1.0, 1e-4);
}

}  // namespace
}  // namespace mlg_stereo
