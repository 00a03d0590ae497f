// Where training pairs come from: a source maps an index to a sample, deterministically and thread-safely,
// so a batch is a function of the step alone and a resumed run sees the same data as an uninterrupted one.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mlg_stereo/training/scene_generator.hpp"

namespace mlg_stereo {

class SampleSource {
 public:
  virtual ~SampleSource() = default;
  // Safe to call from several threads at once with different indices.
  virtual StereoSample sample(uint64_t index) const = 0;
  virtual std::string describe() const = 0;
};

// The procedural scene generator (scene_generator.hpp): an endless stream.
class GeneratedSamples : public SampleSource {
 public:
  GeneratedSamples(SceneGeneratorOptions options, uint64_t seed) : generator_(std::move(options), seed) {}
  StereoSample sample(uint64_t index) const override { return generator_.sample(index); }
  std::string describe() const override;

 private:
  SceneGenerator generator_;
};

// Interleaves sources: index i goes to source i % n, at local index i / n.
class MixedSamples : public SampleSource {
 public:
  explicit MixedSamples(std::vector<std::shared_ptr<const SampleSource>> sources);
  StereoSample sample(uint64_t index) const override;
  std::string describe() const override;

 private:
  std::vector<std::shared_ptr<const SampleSource>> sources_;
};

}  // namespace mlg_stereo
