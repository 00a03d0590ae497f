#include "mlg_stereo/matchers/sgbm_matcher.hpp"

#include <chrono>
#include <limits>
#include <stdexcept>

#include <opencv2/calib3d.hpp>

#include "mlg_stereo/io/image_io.hpp"

namespace mlg_stereo {
namespace {

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

class SgbmMatcher final : public StereoMatcher {
 public:
  explicit SgbmMatcher(const SgbmParameters& params) : params_(params) {}

  std::string name() const override { return "sgbm"; }

  MatchResult match(const cv::Mat& left, const cv::Mat& right, const MatchOptions& options) override {
    if (left.empty() || right.empty()) throw std::invalid_argument("sgbm: empty input image");
    if (left.size() != right.size()) throw std::invalid_argument("sgbm: left and right images differ in size");
    if (options.max_disparity <= 0) throw std::invalid_argument("sgbm: max_disparity must be > 0");
    MatchResult result;
    auto start = std::chrono::steady_clock::now();
    const cv::Mat l = to_grey8(left);
    const cv::Mat r = to_grey8(right);
    result.stage_ms["preprocess"] = ms_since(start);

    const int range = (options.max_disparity + 15) / 16 * 16;  // SGBM needs a multiple of 16
    start = std::chrono::steady_clock::now();
    cv::Mat fixed_point;
    make_sgbm(range)->compute(l, r, fixed_point);
    result.stage_ms["match"] = ms_since(start);

    start = std::chrono::steady_clock::now();
    result.disparity = to_float(fixed_point);
    result.stage_ms["postprocess"] = ms_since(start);
    result.max_disparity_used = range;
    return result;
  }

 private:
  cv::Ptr<cv::StereoSGBM> make_sgbm(int range) const {
    const SgbmParameters& p = params_;
    return cv::StereoSGBM::create(p.min_disparity, range, p.block_size, p.p1, p.p2, p.disp12_max_diff,
                                  p.prefilter_cap, p.uniqueness_ratio, p.speckle_window_size, p.speckle_range,
                                  p.full_dp ? cv::StereoSGBM::MODE_HH : cv::StereoSGBM::MODE_SGBM);
  }

  // CV_16S with 4 fractional bits -> float pixels; OpenCV marks invalid pixels with (min_disparity - 1) * 16.
  cv::Mat to_float(const cv::Mat& fixed_point) const {
    const int invalid_below = params_.min_disparity * 16;
    cv::Mat out(fixed_point.size(), CV_32FC1);
    for (int y = 0; y < fixed_point.rows; ++y) {
      const auto* s = fixed_point.ptr<short>(y);
      float* d = out.ptr<float>(y);
      for (int x = 0; x < fixed_point.cols; ++x) {
        d[x] = s[x] < invalid_below ? std::numeric_limits<float>::quiet_NaN() : s[x] / 16.0f;
      }
    }
    return out;
  }

  SgbmParameters params_;
};

}  // namespace

std::unique_ptr<StereoMatcher> create_sgbm_matcher(const MatcherSpec& spec, const SgbmParameters& params) {
  if (spec.device != "cpu") {
    throw std::runtime_error("sgbm backend runs on the CPU only; device '" + spec.device + "' is not supported");
  }
  if (params.block_size < 1 || params.block_size % 2 == 0) {
    throw std::runtime_error("sgbm: block_size must be odd and positive, got " + std::to_string(params.block_size));
  }
  return std::make_unique<SgbmMatcher>(params);
}

}  // namespace mlg_stereo
