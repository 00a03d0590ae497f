#include "mlg_stereo/network/cpu_attention_kernel.hpp"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define MLG_ATTENTION_AVX2 1
#endif

namespace mlg_stereo {
namespace {

constexpr int64_t kLanes = 8;            // floats per AVX2 register
constexpr int64_t kQueriesPerTask = 64;  // a task: one item's block of queries

int64_t round_up(int64_t n, int64_t m) { return (n + m - 1) / m * m; }

#if MLG_ATTENTION_AVX2
#define MLG_AVX2 __attribute__((target("avx2,fma")))

// exp(x) for x <= 0: 2^n * p(r), x = n ln2 + r, |r| <= ln2 / 2, p the degree-6 Taylor polynomial (relative
// error < 2e-7). Inputs below -87 give about 1.6e-38 instead of underflowing.
MLG_AVX2 inline __m256 exp_nonpositive(__m256 x) {
  x = _mm256_max_ps(x, _mm256_set1_ps(-87.0f));
  const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504f)),
                                   _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);  // ln2 split in two for exactness
  r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), r);
  __m256 p = _mm256_set1_ps(1.0f / 720);
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f / 120));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f / 24));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f / 6));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(0.5f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f));
  const __m256i bits = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(p, _mm256_castsi256_ps(bits));
}

MLG_AVX2 inline float horizontal_sum(__m256 x) {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(x), _mm256_extractf128_ps(x, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(s, _mm_shuffle_ps(s, s, 1)));
}

MLG_AVX2 inline float horizontal_max(__m256 x) {
  __m128 s = _mm_max_ps(_mm256_castps256_ps128(x), _mm256_extractf128_ps(x, 1));
  s = _mm_max_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_max_ss(s, _mm_shuffle_ps(s, s, 1)));
}

// One item's queries [rows x D] against keys kt and values vt stored transposed ([D x lk8], zero padded
// from lk to lk8), into out [rows x D]. logits: lk8 floats of scratch.
template <int D>
MLG_AVX2 void attend_rows(const float* q, int64_t rows, const float* kt, const float* vt, int64_t lk, int64_t lk8,
                          float scale, float* logits, float* out) {
  const __m256 minus_inf = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 tail_valid = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(lk - (lk8 - kLanes))), lane));
  for (int64_t i = 0; i < rows; ++i) {
    __m256 qs[D];
    for (int c = 0; c < D; ++c) qs[c] = _mm256_set1_ps(q[i * D + c] * scale);
    __m256 running_max = minus_inf;
    for (int64_t j = 0; j < lk8; j += kLanes) {
      __m256 acc = _mm256_setzero_ps();
      for (int c = 0; c < D; ++c) acc = _mm256_fmadd_ps(qs[c], _mm256_loadu_ps(kt + c * lk8 + j), acc);
      if (j + kLanes == lk8) acc = _mm256_blendv_ps(minus_inf, acc, tail_valid);  // padded keys weigh 0
      _mm256_storeu_ps(logits + j, acc);
      running_max = _mm256_max_ps(running_max, acc);
    }
    const __m256 max = _mm256_set1_ps(horizontal_max(running_max));
    __m256 sum = _mm256_setzero_ps();
    __m256 acc[D];
    for (int c = 0; c < D; ++c) acc[c] = _mm256_setzero_ps();
    for (int64_t j = 0; j < lk8; j += kLanes) {
      const __m256 p = exp_nonpositive(_mm256_sub_ps(_mm256_loadu_ps(logits + j), max));
      sum = _mm256_add_ps(sum, p);
      for (int c = 0; c < D; ++c) acc[c] = _mm256_fmadd_ps(p, _mm256_loadu_ps(vt + c * lk8 + j), acc[c]);
    }
    const float inverse = 1.0f / horizontal_sum(sum);
    for (int c = 0; c < D; ++c) out[i * D + c] = horizontal_sum(acc[c]) * inverse;
  }
}

bool cpu_has_avx2_fma() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}
#endif  // MLG_ATTENTION_AVX2

// [lk x d] rows -> [d x lk8] columns, zero padded.
void transpose_padded(const float* x, int64_t lk, int64_t d, int64_t lk8, float* out) {
  std::fill(out, out + d * lk8, 0.0f);
  for (int64_t j = 0; j < lk; ++j) {
    for (int64_t c = 0; c < d; ++c) out[c * lk8 + j] = x[j * d + c];
  }
}

template <int D>
void run_fused(const float* q, const float* k, const float* v, int64_t items, int64_t lq, int64_t lk, float* out) {
#if MLG_ATTENTION_AVX2
  const int64_t lk8 = round_up(lk, kLanes), blocks = (lq + kQueriesPerTask - 1) / kQueriesPerTask;
  const float scale = 1.0f / std::sqrt(static_cast<float>(D));
  at::parallel_for(0, items * blocks, 1, [&](int64_t begin, int64_t end) {
    std::vector<float> kt(D * lk8), vt(D * lk8), logits(lk8);
    int64_t loaded = -1;  // the item whose keys are in kt/vt
    for (int64_t task = begin; task < end; ++task) {
      const int64_t item = task / blocks, first = (task % blocks) * kQueriesPerTask;
      if (item != loaded) {
        transpose_padded(k + item * lk * D, lk, D, lk8, kt.data());
        transpose_padded(v + item * lk * D, lk, D, lk8, vt.data());
        loaded = item;
      }
      const int64_t rows = std::min(kQueriesPerTask, lq - first);
      const int64_t offset = (item * lq + first) * D;
      attend_rows<D>(q + offset, rows, kt.data(), vt.data(), lk, lk8, scale, logits.data(), out + offset);
    }
  });
#endif
}

}  // namespace

bool fused_cpu_attention_applies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
#if MLG_ATTENTION_AVX2
  if (q.dim() < 2 || k.dim() != q.dim() || v.dim() != q.dim()) return false;
  const auto d = q.size(-1);
  const bool width_ok = (d == 8 || d == 16 || d == 32) && k.size(-1) == d && v.size(-1) == d;
  const bool no_grad = !(q.requires_grad() || k.requires_grad() || v.requires_grad());
  const bool cpu_float = q.device().is_cpu() && q.scalar_type() == torch::kFloat &&
                         k.scalar_type() == torch::kFloat && v.scalar_type() == torch::kFloat;
  return width_ok && no_grad && cpu_float && k.size(-2) > 0 && cpu_has_avx2_fma();
#else
  return false;
#endif
}

torch::Tensor fused_cpu_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  TORCH_CHECK(fused_cpu_attention_applies(q, k, v), "fused_cpu_attention: unsupported tensors ", q.sizes(), " ",
              k.sizes(), " ", v.sizes());
  const int64_t d = q.size(-1), lq = q.size(-2), lk = k.size(-2);
  const auto qc = q.contiguous(), kc = k.contiguous(), vc = v.contiguous();
  const int64_t items = lq == 0 ? 0 : qc.numel() / (lq * d);
  TORCH_CHECK(kc.numel() == items * lk * d && vc.numel() == items * lk * d,
              "fused_cpu_attention: q, k and v must share their leading dimensions");
  auto out = torch::empty(q.sizes(), qc.options());
  const float *qp = qc.data_ptr<float>(), *kp = kc.data_ptr<float>(), *vp = vc.data_ptr<float>();
  float* op = out.data_ptr<float>();
  if (d == 8) run_fused<8>(qp, kp, vp, items, lq, lk, op);
  if (d == 16) run_fused<16>(qp, kp, vp, items, lq, lk, op);
  if (d == 32) run_fused<32>(qp, kp, vp, items, lq, lk, op);
  return out;
}

}  // namespace mlg_stereo
