// A stereo dataset on disk (stereo_datasets.hpp layouts) as a training SampleSource: pairs with ground truth,
// visited in a seeded random order that reshuffles every pass. Needs OpenCV to read the files.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mlg_stereo/io/stereo_datasets.hpp"
#include "mlg_stereo/training/sample_source.hpp"

namespace mlg_stereo {

// What both sources below share: a list of pairs on disk, visited in a seeded random order that reshuffles
// every pass.
class ShuffledPairs : public SampleSource {
 public:
  std::string describe() const override { return description_; }
  size_t size() const { return entries_.size(); }
  // The pairs in listing order (not the shuffled order of sample()).
  const std::vector<StereoDatasetEntry>& entries() const { return entries_; }

 protected:
  explicit ShuffledPairs(uint64_t seed) : seed_(seed) {}
  const StereoDatasetEntry& entry(uint64_t index) const;  // the pair at `index` of the shuffled passes

  std::vector<StereoDatasetEntry> entries_;
  std::string description_;

 private:
  uint64_t seed_;
};

class DatasetSamples : public ShuffledPairs {
 public:
  // Entries without ground truth are dropped; throws std::runtime_error naming root when none is left.
  DatasetSamples(StereoDatasetKind kind, const std::string& root, uint64_t seed);
  // "KIND:ROOT", KIND one of sceneflow, middeval3, middlebury2001, kitti2012, kitti2015, eth3d.
  static DatasetSamples from_spec(const std::string& spec, uint64_t seed);

  StereoSample sample(uint64_t index) const override;
};

// Real pairs without ground truth, for the self-supervised loss: specs "KIND:ROOT" or "KIND:ROOT@FIRST..LAST"
// (pair names compared as strings, both ends included; any dataset kind, its ground truth unused), pooled
// and visited in a seeded random order that reshuffles every pass. Samples have labelled = false.
class UnlabelledSamples : public ShuffledPairs {
 public:
  // Throws std::invalid_argument on a malformed spec, std::runtime_error naming the root when it has no pair
  // in the range.
  UnlabelledSamples(const std::vector<std::string>& specs, uint64_t seed);

  StereoSample sample(uint64_t index) const override;
};

// A dataset sample as tensors: RGB 3 x H x W in [0, 255] (grey replicated, 16-bit scaled down), disparity
// 1 x H x W with NaN unknown, valid 1 x H x W (finite ground truth).
StereoSample to_stereo_sample(const StereoDatasetSample& sample);

}  // namespace mlg_stereo
