// Deterministic scalar random numbers for the scene generator. splitmix64 with our own uniform mapping, because
// std:: distributions differ between standard libraries and the samples must not depend on the toolchain.
#pragma once

#include <cmath>
#include <cstdint>

namespace mlg_stereo {
namespace training_detail {

inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

class SceneRandom {
 public:
  explicit SceneRandom(uint64_t seed) : state_(seed) {}

  uint64_t next_u64() { return mix64(state_ += 0x9E3779B97F4A7C15ull); }
  // [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Scale-free sizes and wavelengths: uniform in log space, lo and hi > 0.
  double log_uniform(double lo, double hi) { return lo * std::exp(std::log(hi / lo) * uniform()); }
  double symmetric(double magnitude) { return uniform(-magnitude, magnitude); }
  // Inclusive range [lo, hi].
  int64_t integer(int64_t lo, int64_t hi) {
    if (hi <= lo) return lo;
    return lo + static_cast<int64_t>(next_u64() % static_cast<uint64_t>(hi - lo + 1));
  }
  bool chance(double p) { return uniform() < p; }

 private:
  uint64_t state_;
};

}  // namespace training_detail
}  // namespace mlg_stereo
