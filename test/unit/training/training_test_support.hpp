// Data sources the trainer's tests share.
#pragma once

#include <string>
#include <utility>

#include "mlg_stereo/training/sample_source.hpp"

namespace mlg_stereo {
namespace test {

// One fixed pair, returned for every index: what overfitting (or pulling towards a teacher) needs.
class OnePair : public SampleSource {
 public:
  explicit OnePair(StereoSample s) : s_(std::move(s)) {}
  StereoSample sample(uint64_t) const override { return s_; }
  std::string describe() const override { return "one pair"; }

 private:
  StereoSample s_;
};

}  // namespace test
}  // namespace mlg_stereo
