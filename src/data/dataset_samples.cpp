#include "mlg_stereo/data/dataset_samples.hpp"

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

// Position of `index` in its pass's own permutation of n entries (Fisher-Yates, seeded per pass).
uint64_t shuffled(uint64_t n, uint64_t index, uint64_t seed) {
  const uint64_t pass = index / n;
  std::vector<uint64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  uint64_t state = mix(seed ^ mix(pass));
  for (uint64_t i = n - 1; i > 0; --i) {
    state = mix(state);
    std::swap(order[i], order[state % (i + 1)]);
  }
  return order[index % n];
}

std::pair<StereoDatasetKind, std::string> split_spec(const std::string& spec, const char* example) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size()) {
    throw std::invalid_argument("dataset '" + spec + "': expected KIND:ROOT, e.g. " + example);
  }
  return {parse_stereo_dataset_kind(spec.substr(0, colon)), spec.substr(colon + 1)};
}

}  // namespace

const StereoDatasetEntry& ShuffledPairs::entry(uint64_t index) const {
  return entries_[shuffled(entries_.size(), index, seed_)];
}

DatasetSamples::DatasetSamples(StereoDatasetKind kind, const std::string& root, uint64_t seed)
    : ShuffledPairs(seed) {
  for (auto& e : list_stereo_dataset(kind, root)) {
    if (!e.disparity.empty()) entries_.push_back(std::move(e));
  }
  if (entries_.empty()) throw std::runtime_error(root + ": no " + to_string(kind) + " pairs with ground truth");
  description_ = to_string(kind) + " " + root + " (" + std::to_string(entries_.size()) + " pairs)";
}

DatasetSamples DatasetSamples::from_spec(const std::string& spec, uint64_t seed) {
  const auto [kind, root] = split_spec(spec, "sceneflow:/data/SceneFlow");
  return DatasetSamples(kind, root, seed);
}

StereoSample DatasetSamples::sample(uint64_t index) const {
  return to_stereo_sample(read_stereo_sample(entry(index)));
}

UnlabelledSamples::UnlabelledSamples(const std::vector<std::string>& specs, uint64_t seed) : ShuffledPairs(seed) {
  for (const auto& spec : specs) {
    const auto at = spec.rfind('@');
    const auto [kind, root] = split_spec(spec.substr(0, at), "sequence:/data/karlsruhe_0023@000000..000029");
    std::string first, last;
    if (at != std::string::npos) {
      const std::string range = spec.substr(at + 1);
      const auto dots = range.find("..");
      if (dots == std::string::npos || dots == 0 || dots + 2 == range.size()) {
        throw std::invalid_argument("unlabelled pairs '" + spec + "': expected @FIRST..LAST after the root");
      }
      first = range.substr(0, dots), last = range.substr(dots + 2);
    }
    size_t taken = 0;
    for (auto& e : list_stereo_dataset(kind, root)) {
      if (at != std::string::npos && (e.name < first || e.name > last)) continue;
      e.disparity.clear(), e.nonocc.clear();  // never read: these pairs train without ground truth
      entries_.push_back(std::move(e));
      ++taken;
    }
    if (taken == 0) throw std::runtime_error(root + ": no " + to_string(kind) + " pairs" + (at == std::string::npos ? "" : " in " + spec.substr(at + 1)));
    description_ += (description_.empty() ? "" : ", ") + root + " (" + std::to_string(taken) + " pairs)";
  }
  if (entries_.empty()) throw std::invalid_argument("unlabelled pairs: no spec given");
  description_ = "unlabelled " + description_;
}

StereoSample UnlabelledSamples::sample(uint64_t index) const {
  const auto& e = entry(index);
  const auto pair = read_stereo_sample(e);
  StereoSample out;
  out.left = rgb_tensor(pair.left, e.left);
  out.right = rgb_tensor(pair.right, e.right);
  const auto h = out.left.size(1), w = out.left.size(2);
  if (out.right.size(1) != h || out.right.size(2) != w) throw std::runtime_error(e.right + ": size differs from " + e.left);
  out.disparity = torch::zeros({1, h, w});
  out.valid = torch::zeros({1, h, w});
  out.surface = torch::zeros({1, h, w}, torch::kLong);
  out.labelled = false;
  return out;
}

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
