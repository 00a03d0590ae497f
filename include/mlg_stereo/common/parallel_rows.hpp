// Independent rows (or any items) split over libtorch's OpenMP threads, for the CPU stages outside the network.
#pragma once

#include <cstdint>

#include <ATen/Parallel.h>

namespace mlg_stereo {

// Calls body(begin, end) on consecutive ranges of [0, count) that cover it, one per thread of libtorch's team.
// Not cv::parallel_for_: OpenCV's TBB workers then compete for the cores with libtorch's OpenMP threads, which
// spin after each of the network's parallel regions (band refinement 10.4 against 7.8 ms at the live settings,
// docs/performance.md); libtorch's threads are the ones that just ran the network.
template <class Body>
void parallel_rows(int count, const Body& body) {
  at::parallel_for(0, count, 1,
                   [&](int64_t begin, int64_t end) { body(static_cast<int>(begin), static_cast<int>(end)); });
}

}  // namespace mlg_stereo
