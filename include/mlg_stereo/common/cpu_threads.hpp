// One place that sets up the CPU runtime for the network: thread counts and the allocator.
#pragma once

namespace mlg_stereo {

// Sets libtorch's intra-op threads to `threads` (<= 0: every core) and makes OpenBLAS single-threaded.
// libtorch already splits work across its OpenMP threads; OpenBLAS's own pthread pool on top of them
// oversubscribes the cores, and its spinning threads lose their time slices whenever anything else runs
// (a data-loader thread, another process). Measured on 2 cores: a tiny training step 3.53 s -> 2.15 s, and a
// 16 x 257 x 257 attention bmm under load from 60-120 ms to 1.6 ms. Returns the thread count set.
int set_cpu_threads(int threads);

// libtorch's CPU allocator is plain malloc. glibc serves every block over its mmap threshold with a fresh
// mmap and returns it on free, so each frame page-faults its large tensors (the GAPC, the cost volumes) in
// again. Keeping them in the heap and not trimming it lets the next frame reuse the pages: tiny at 640x480,
// 8 iterations, 4.39-5.35 s -> 3.20-3.51 s; a training step 2.34 -> 2.20 s. The process keeps its peak
// resident size between frames, which a frame-by-frame node reaches on every frame anyway. No-op off glibc.
void reuse_freed_memory();
// Hands the freed heap back to the system now (between benchmark cases of different sizes).
void release_freed_memory();

// How many threads an at::parallel_for of `items` independent items runs on when called from our own code.
// at::parallel_for is a header template that is parallel only in translation units compiled with OpenMP where
// libtorch's ATen uses it (CMake's MLG_STEREO_OPENMP); without, every kernel of ours runs on one core.
int kernel_threads(int items = 64);

// Both of the above, once per process for the allocator; what every command and matcher calls.
int configure_cpu_runtime(int threads);

}  // namespace mlg_stereo
