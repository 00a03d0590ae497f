// One place that sets how many CPU threads the network uses.
#pragma once

namespace mlg_stereo {

// Sets libtorch's intra-op threads to `threads` (<= 0: every core) and makes OpenBLAS single-threaded.
// libtorch already splits work across its OpenMP threads; OpenBLAS's own pthread pool on top of them
// oversubscribes the cores, and its spinning threads lose their time slices whenever anything else runs
// (a data-loader thread, another process). Measured on 2 cores: a tiny training step 3.53 s -> 2.15 s, and a
// 16 x 257 x 257 attention bmm under load from 60-120 ms to 1.6 ms. Returns the thread count set.
int set_cpu_threads(int threads);

}  // namespace mlg_stereo
