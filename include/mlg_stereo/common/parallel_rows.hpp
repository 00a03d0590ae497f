// Independent rows (or any items) split over libtorch's OpenMP threads, for the CPU stages outside the network.
#pragma once

#include <cstdint>

#include <ATen/Parallel.h>

namespace mlg_stereo {

// Calls body(begin, end) on consecutive ranges of [0, count) that cover it, one per thread of libtorch's team.
// Not cv::parallel_for_: OpenCV's TBB workers sleep between the network's stages and wake late, so a short
// stage split into few items often ran whole on the calling thread (perf: the band refinement's eight SGM
// paths in two groups, both on it), while libtorch's threads are the ones that just spun in the network.
template <class Body>
void parallel_rows(int count, const Body& body) {
  at::parallel_for(0, count, 1,
                   [&](int64_t begin, int64_t end) { body(static_cast<int>(begin), static_cast<int>(end)); });
}

}  // namespace mlg_stereo
