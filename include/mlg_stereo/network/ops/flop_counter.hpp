// Counting the floating-point operations of a forward pass, so that each stage's time can be set against what
// the cores achieve on its operator kinds (`mlg_stereo bench --flops`). libtorch's convolutions and matrix
// products are counted from their shapes through a RecordFunction callback (the outermost one only, so that
// conv2d -> convolution -> mkldnn_convolution counts once); the package's own CPU kernels, which libtorch does
// not see, add theirs. Element-wise operations, norms, softmax and sampling are not counted (a multiply-add
// counts as 2 FLOPs).
#pragma once

#include <cstdint>
#include <memory>

namespace mlg_stereo {

// While one lives, operations are counted (process-wide, all threads). One at a time: a second throws
// std::logic_error.
class FlopCount {
 public:
  FlopCount();
  ~FlopCount();
  FlopCount(const FlopCount&) = delete;
  FlopCount& operator=(const FlopCount&) = delete;
  double flops() const;  // counted since construction

 private:
  uint64_t handle_ = 0;
};

bool counting_flops();         // cheap: the hand-written kernels ask before they compute a count
void add_flops(double flops);  // no-op unless counting
double flops_counted();        // the running total of the live FlopCount, 0 without one

}  // namespace mlg_stereo
