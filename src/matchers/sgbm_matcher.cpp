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
  SgbmMatcher(const SgbmParameters& params, std::string preset) : params_(params), preset_(std::move(preset)) {}

  std::string name() const override { return preset_ == kDefaultSgbmPreset ? "sgbm" : "sgbm (" + preset_ + " preset)"; }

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
    result.max_disparity_used = range;
    if (params_.min_disparity + range >= l.cols) {
      // No column has its whole range inside the image: OpenCV answers nowhere in SGBM mode and, in 3-way
      // mode, fails an assertion and aborts the process while cleaning up (OpenCV 4.6).
      result.disparity = cv::Mat(l.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
      return result;
    }
    start = std::chrono::steady_clock::now();
    cv::Mat fixed_point;
    make_sgbm(range)->compute(l, r, fixed_point);
    result.stage_ms["match"] = ms_since(start);

    start = std::chrono::steady_clock::now();
    result.disparity = to_float(fixed_point);
    result.stage_ms["postprocess"] = ms_since(start);
    return result;
  }

 private:
  cv::Ptr<cv::StereoSGBM> make_sgbm(int range) const {
    const SgbmParameters& p = params_;
    return cv::StereoSGBM::create(p.min_disparity, range, p.block_size, p.p1, p.p2, p.disp12_max_diff,
                                  p.prefilter_cap, p.uniqueness_ratio, p.speckle_window_size, p.speckle_range,
                                  p.full_dp     ? cv::StereoSGBM::MODE_HH
                                  : p.three_way ? cv::StereoSGBM::MODE_SGBM_3WAY
                                                : cv::StereoSGBM::MODE_SGBM);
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
  std::string preset_;
};

}  // namespace

const std::vector<std::string>& sgbm_preset_names() {
  static const std::vector<std::string> names{"stereo_image_proc", "opencv"};
  return names;
}

std::string sgbm_preset_names_text() {
  std::string text;
  for (const auto& n : sgbm_preset_names()) text += (text.empty() ? "" : " | ") + n;
  return text;
}

SgbmParameters sgbm_preset(const std::string& name) {
  SgbmParameters p;
  if (name == "stereo_image_proc") return p;
  if (name == "opencv") {
    p.block_size = 5;
    p.p1 = 8 * p.block_size * p.block_size;
    p.p2 = 32 * p.block_size * p.block_size;
    p.three_way = true;
    p.uniqueness_ratio = 10;
    p.speckle_window_size = 100;
    p.speckle_range = 2;
    p.disp12_max_diff = 1;
    p.prefilter_cap = 63;
    return p;
  }
  throw std::invalid_argument("unknown SGBM preset '" + name + "' (allowed: " + sgbm_preset_names_text() + ")");
}

std::unique_ptr<StereoMatcher> create_sgbm_matcher(const MatcherSpec& spec) {
  if (spec.device != "cpu") {
    throw std::runtime_error("sgbm backend runs on the CPU only; device '" + spec.device + "' is not supported");
  }
  try {
    return std::make_unique<SgbmMatcher>(sgbm_preset(spec.sgbm_preset), spec.sgbm_preset);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("sgbm: ") + e.what());
  }
}

}  // namespace mlg_stereo
