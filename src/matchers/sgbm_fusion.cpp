#include "mlg_stereo/matchers/sgbm_fusion.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "mlg_stereo/matchers/guided_refinement.hpp"

namespace mlg_stereo {
namespace {

constexpr float kNoMatchCost = 48.0f;  // every census bit differs

// `who` names the function in the message; `estimate_name` the disparity argument.
void validate_views(const char* who, const char* estimate_name, const cv::Mat& left, const cv::Mat& right,
                    const cv::Mat& estimate, const cv::Mat& sgbm, int window) {
  const std::string w = std::string(who) + ": ";
  if (left.empty() || left.type() != CV_8UC1) throw std::invalid_argument(w + "left must be CV_8UC1");
  const auto same = [&](const cv::Mat& m, int type) { return m.size() == left.size() && m.type() == type; };
  if (!same(right, CV_8UC1)) throw std::invalid_argument(w + "right must be CV_8UC1 of the left's size");
  if (!same(estimate, CV_32FC1)) {
    throw std::invalid_argument(w + estimate_name + " must be CV_32FC1 of the left's size");
  }
  if (!same(sgbm, CV_32FC1)) throw std::invalid_argument(w + "sgbm must be CV_32FC1 of the left's size");
  if (window < 1 || window > 15 || window % 2 == 0) {
    throw std::invalid_argument(w + "window " + std::to_string(window) + " must be odd, 1..15");
  }
}

void validate(const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate, const cv::Mat& sgbm,
              const SgbmFusionOptions& o) {
  validate_views("fuse_with_sgbm", "estimate", left, right, estimate, sgbm, o.window);
  if (!(o.margin >= 0 && o.margin <= 48)) {
    throw std::invalid_argument("fuse_with_sgbm: margin " + std::to_string(o.margin) + " outside 0..48");
  }
}

}  // namespace

namespace detail {

cv::Mat census_cost_of_field(const std::vector<uint64_t>& cl, const std::vector<uint64_t>& cr, const cv::Mat& field) {
  const int W = field.cols, H = field.rows;
  if (field.type() != CV_32FC1 || cl.size() != static_cast<size_t>(W) * H || cr.size() != cl.size()) {
    throw std::invalid_argument("census_cost_of_field: field must be CV_32FC1 with one census word a pixel");
  }
  cv::Mat cost(H, W, CV_32FC1);
  for (int y = 0; y < H; ++y) {
    const float* d = field.ptr<float>(y);
    float* c = cost.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const long di = std::isfinite(d[x]) ? std::lround(d[x]) : -1;
      const size_t p = static_cast<size_t>(y) * W + x;
      c[x] = (di < 0 || di > x) ? kNoMatchCost : static_cast<float>(__builtin_popcountll(cl[p] ^ cr[p - di]));
    }
  }
  return cost;
}

}  // namespace detail

namespace {

// The census costs of the estimate and of SGBM's field (its holes filled by the estimate, so that both
// window means are over the same pixels and differ only where the two disparities do), each averaged over a
// window x window square. CV_32FC1 each.
struct WindowCosts {
  cv::Mat estimate, sgbm;
};
WindowCosts window_census_costs(const char* caller, const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate,
                                const cv::Mat& sgbm, int window, const CensusViews* census) {
  CensusViews own;
  const CensusViews& views = census_or_own(caller, left, right, census, own);
  cv::Mat candidate = estimate.clone();
  sgbm.copyTo(candidate, sgbm == sgbm);  // where SGBM is not NaN
  WindowCosts c{detail::census_cost_of_field(views.left, views.right, estimate),
                detail::census_cost_of_field(views.left, views.right, candidate)};
  const cv::Size box(window, window);
  cv::blur(c.estimate, c.estimate, box, cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::blur(c.sgbm, c.sgbm, box, cv::Point(-1, -1), cv::BORDER_REPLICATE);
  return c;
}

}  // namespace

SgbmFusion fuse_with_sgbm(const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate, const cv::Mat& sgbm,
                          const SgbmFusionOptions& options, const CensusViews* census) {
  validate(left, right, estimate, sgbm, options);
  const WindowCosts costs = window_census_costs("fuse_with_sgbm", left, right, estimate, sgbm, options.window, census);
  const cv::Mat &cost_estimate = costs.estimate, &cost_sgbm = costs.sgbm;

  SgbmFusion out;
  out.disparity = estimate.clone();
  out.from_sgbm = cv::Mat::zeros(estimate.size(), CV_8UC1);
  for (int y = 0; y < estimate.rows; ++y) {
    const float *s = sgbm.ptr<float>(y), *ce = cost_estimate.ptr<float>(y), *cs = cost_sgbm.ptr<float>(y);
    float* d = out.disparity.ptr<float>(y);
    uint8_t* m = out.from_sgbm.ptr<uint8_t>(y);
    for (int x = 0; x < estimate.cols; ++x) {
      // A NaN estimate has cost 48 everywhere: any finite SGBM answer with a lower cost replaces it.
      if (!std::isfinite(s[x]) || !(cs[x] + options.margin < ce[x])) continue;
      d[x] = s[x];
      m[x] = 255;
    }
  }
  out.sgbm_pixels = cv::countNonZero(out.from_sgbm);
  return out;
}

cv::Mat average_with_sgbm(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity, const cv::Mat& sgbm,
                          const SgbmAveragingOptions& o, const CensusViews* census) {
  validate_views("average_with_sgbm", "disparity", left, right, disparity, sgbm, o.window);
  if (!(o.agreement_px >= 0)) {
    throw std::invalid_argument("average_with_sgbm: agreement_px " + std::to_string(o.agreement_px) + " below 0");
  }
  if (!(o.sgbm_weight >= 0 && o.sgbm_weight <= 1)) {
    throw std::invalid_argument("average_with_sgbm: sgbm_weight " + std::to_string(o.sgbm_weight) + " outside 0..1");
  }
  if (!std::isfinite(o.census_margin)) throw std::invalid_argument("average_with_sgbm: census_margin must be finite");
  const WindowCosts costs = window_census_costs("average_with_sgbm", left, right, disparity, sgbm, o.window, census);
  cv::Mat out = disparity.clone();
  const float w = static_cast<float>(o.sgbm_weight), limit = static_cast<float>(o.agreement_px);
  const float margin = static_cast<float>(o.census_margin);
  for (int y = 0; y < out.rows; ++y) {
    const float *s = sgbm.ptr<float>(y), *ce = costs.estimate.ptr<float>(y), *cs = costs.sgbm.ptr<float>(y);
    float* d = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x) {
      // NaN on either side fails the first comparison: no average.
      if (std::fabs(d[x] - s[x]) < limit && cs[x] <= ce[x] + margin) d[x] += w * (s[x] - d[x]);
    }
  }
  return out;
}

}  // namespace mlg_stereo
