#include "mlg_stereo/io/dataset_samples.hpp"

#include <algorithm>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace mlg_stereo {
namespace {

// splitmix64 step: a portable seeded shuffle (std::shuffle differs between standard libraries).
uint64_t mix(uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

torch::Tensor rgb_tensor(const cv::Mat& image, const std::string& name) {
  cv::Mat rgb;
  switch (image.channels()) {
    case 1: cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB); break;
    case 3: cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB); break;
    case 4: cv::cvtColor(image, rgb, cv::COLOR_BGRA2RGB); break;
    default: throw std::runtime_error(name + ": unsupported channel count " + std::to_string(image.channels()));
  }
  cv::Mat f;
  rgb.convertTo(f, CV_32F, image.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
  return torch::from_blob(f.data, {f.rows, f.cols, 3}, torch::kFloat).permute({2, 0, 1}).clone();
}

}  // namespace

DatasetSamples::DatasetSamples(StereoDatasetKind kind, const std::string& root, uint64_t seed) : seed_(seed) {
  for (auto& e : list_stereo_dataset(kind, root)) {
    if (!e.disparity.empty()) entries_.push_back(std::move(e));
  }
  if (entries_.empty()) throw std::runtime_error(root + ": no " + to_string(kind) + " pairs with ground truth");
  description_ = to_string(kind) + " " + root + " (" + std::to_string(entries_.size()) + " pairs)";
}

DatasetSamples DatasetSamples::from_spec(const std::string& spec, uint64_t seed) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size()) {
    throw std::invalid_argument("dataset '" + spec + "': expected KIND:ROOT, e.g. sceneflow:/data/SceneFlow");
  }
  return DatasetSamples(parse_stereo_dataset_kind(spec.substr(0, colon)), spec.substr(colon + 1), seed);
}

StereoSample DatasetSamples::sample(uint64_t index) const {
  // Position index % n of pass index / n, in that pass's own permutation (Fisher-Yates, seeded per pass).
  const uint64_t n = entries_.size(), pass = index / n;
  std::vector<uint64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  uint64_t state = mix(seed_ ^ mix(pass));
  for (uint64_t i = n - 1; i > 0; --i) {
    state = mix(state);
    std::swap(order[i], order[state % (i + 1)]);
  }
  return to_stereo_sample(read_stereo_sample(entries_[order[index % n]]));
}

std::string DatasetSamples::describe() const { return description_; }

StereoSample to_stereo_sample(const StereoDatasetSample& s) {
  if (s.disparity.empty()) throw std::runtime_error(s.name + ": no ground-truth disparity");
  StereoSample out;
  out.left = rgb_tensor(s.left, s.name);
  out.right = rgb_tensor(s.right, s.name);
  cv::Mat d;
  s.disparity.convertTo(d, CV_32F);
  out.disparity = torch::from_blob(d.data, {1, d.rows, d.cols}, torch::kFloat).clone();
  out.valid = torch::isfinite(out.disparity).to(torch::kFloat);
  out.disparity = torch::nan_to_num(out.disparity, 0.0);
  out.surface = torch::zeros({1, d.rows, d.cols}, torch::kLong);
  return out;
}

}  // namespace mlg_stereo
