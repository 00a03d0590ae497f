#include "mlg_stereo/matchers/sgbm_fusion.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "mlg_stereo/matchers/guided_refinement.hpp"

namespace mlg_stereo {
namespace {

constexpr float kNoMatchCost = 48.0f;  // every census bit differs

void validate(const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate, const cv::Mat& sgbm,
              const SgbmFusionOptions& o) {
  if (left.empty() || left.type() != CV_8UC1) throw std::invalid_argument("fuse_with_sgbm: left must be CV_8UC1");
  const auto same = [&](const cv::Mat& m, int type) { return m.size() == left.size() && m.type() == type; };
  if (!same(right, CV_8UC1)) throw std::invalid_argument("fuse_with_sgbm: right must be CV_8UC1 of the left's size");
  if (!same(estimate, CV_32FC1)) {
    throw std::invalid_argument("fuse_with_sgbm: estimate must be CV_32FC1 of the left's size");
  }
  if (!same(sgbm, CV_32FC1)) throw std::invalid_argument("fuse_with_sgbm: sgbm must be CV_32FC1 of the left's size");
  if (o.window < 1 || o.window > 15 || o.window % 2 == 0) {
    throw std::invalid_argument("fuse_with_sgbm: window " + std::to_string(o.window) + " must be odd, 1..15");
  }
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

SgbmFusion fuse_with_sgbm(const cv::Mat& left, const cv::Mat& right, const cv::Mat& estimate, const cv::Mat& sgbm,
                          const SgbmFusionOptions& options) {
  validate(left, right, estimate, sgbm, options);
  const auto cl = detail::census_7x7(left), cr = detail::census_7x7(right);
  // The SGBM candidate is SGBM's field with its holes filled by the estimate, so that both window means are
  // over the same pixels and differ only where the two disparities do.
  cv::Mat candidate = estimate.clone();
  const cv::Mat answered = (sgbm == sgbm);  // 255 where SGBM is not NaN
  sgbm.copyTo(candidate, answered);
  cv::Mat cost_estimate = detail::census_cost_of_field(cl, cr, estimate);
  cv::Mat cost_sgbm = detail::census_cost_of_field(cl, cr, candidate);
  const cv::Size box(options.window, options.window);
  cv::blur(cost_estimate, cost_estimate, box, cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::blur(cost_sgbm, cost_sgbm, box, cv::Point(-1, -1), cv::BORDER_REPLICATE);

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

cv::Mat average_with_sgbm(const cv::Mat& disparity, const cv::Mat& sgbm, double agreement_px, double sgbm_weight) {
  if (disparity.empty() || disparity.type() != CV_32FC1) {
    throw std::invalid_argument("average_with_sgbm: disparity must be CV_32FC1");
  }
  if (sgbm.size() != disparity.size() || sgbm.type() != CV_32FC1) {
    throw std::invalid_argument("average_with_sgbm: sgbm must be CV_32FC1 of the disparity's size");
  }
  if (!(agreement_px >= 0)) {
    throw std::invalid_argument("average_with_sgbm: agreement_px " + std::to_string(agreement_px) + " below 0");
  }
  if (!(sgbm_weight >= 0 && sgbm_weight <= 1)) {
    throw std::invalid_argument("average_with_sgbm: sgbm_weight " + std::to_string(sgbm_weight) + " outside 0..1");
  }
  cv::Mat out = disparity.clone();
  const float w = static_cast<float>(sgbm_weight), limit = static_cast<float>(agreement_px);
  for (int y = 0; y < out.rows; ++y) {
    const float* s = sgbm.ptr<float>(y);
    float* d = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x) {
      // NaN on either side fails the comparison: no average.
      if (std::fabs(d[x] - s[x]) < limit) d[x] += w * (s[x] - d[x]);
    }
  }
  return out;
}

}  // namespace mlg_stereo
