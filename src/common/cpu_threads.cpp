#include "mlg_stereo/common/cpu_threads.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>

#include <ATen/Parallel.h>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "mlg_stereo/common/parallel_rows.hpp"

namespace mlg_stereo {

int set_cpu_threads(int threads) {
  const int n = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(n);
  // Looked up at run time: libtorch may be linked against OpenBLAS, MKL or reference BLAS.
  using SetThreads = void (*)(int);
  if (auto* f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(1);
  return n;
}

void reuse_freed_memory() {
#ifdef __GLIBC__
  mallopt(M_MMAP_MAX, 0);                   // large blocks from the heap, not from per-block mappings
  mallopt(M_TRIM_THRESHOLD, -1);            // and kept there for the next frame (-1: never trimmed by free)
#endif
}

void release_freed_memory() {
#ifdef __GLIBC__
  malloc_trim(0);
#endif
}

int kernel_threads(int items) {
  std::atomic<int> chunks{0};  // each thread of the team gets one range at most
  parallel_rows(items, [&](int, int) { ++chunks; });
  return chunks.load();
}

int configure_cpu_runtime(int threads) {
  static std::once_flag allocator_once;
  std::call_once(allocator_once, reuse_freed_memory);
  return set_cpu_threads(threads);
}

}  // namespace mlg_stereo
