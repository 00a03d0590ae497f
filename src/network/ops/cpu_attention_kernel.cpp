#include "mlg_stereo/network/ops/cpu_attention_kernel.hpp"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <vector>

#include "mlg_stereo/network/ops/cpu_features.hpp"
#include "mlg_stereo/network/ops/flop_counter.hpp"

#if MLG_AVX2_KERNELS
#include <immintrin.h>
#endif

namespace mlg_stereo {
namespace {

constexpr int64_t kLanes = 8;            // floats per AVX2 register
constexpr int64_t kQueriesPerTask = 64;  // a task: one item's block of queries

int64_t round_up(int64_t n, int64_t m) { return (n + m - 1) / m * m; }

#if MLG_AVX2_KERNELS

// exp(x) for x <= 0: 2^n * p(r), x = n ln2 + r, |r| <= ln2 / 2, p the degree-6 Taylor polynomial (relative
// error < 2e-7). Inputs below -87 give about 1.6e-38 instead of underflowing.
// The constants both vector widths use: exp's lower bound, log2(e), ln2 split in two for exactness, and the
// Taylor coefficients from x^6 down.
constexpr float kExpFloor = -87.0f, kLog2e = 1.44269504f, kLn2High = 0.693359375f, kLn2Low = -2.12194440e-4f;
constexpr float kTaylor[] = {1.0f / 720, 1.0f / 120, 1.0f / 24, 1.0f / 6, 0.5f, 1.0f, 1.0f};

MLG_AVX2 inline __m256 exp_nonpositive(__m256 x) {
  x = _mm256_max_ps(x, _mm256_set1_ps(kExpFloor));
  const __m256 n =
      _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(kLog2e)), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(kLn2High), x);
  r = _mm256_fnmadd_ps(n, _mm256_set1_ps(kLn2Low), r);
  __m256 p = _mm256_set1_ps(kTaylor[0]);
  for (size_t i = 1; i < std::size(kTaylor); ++i) p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(kTaylor[i]));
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

// One item's queries (rows of D floats, q_stride apart) against keys kt and values vt stored transposed
// ([D x lk8], zero padded from lk to lk8), into rows of out (out_stride apart). logits: lk8 floats of scratch.
template <int D>
MLG_AVX2 void attend_rows(const float* q, int64_t q_stride, int64_t rows, const float* kt, const float* vt, int64_t lk,
                          int64_t lk8, float scale, float* logits, float* out, int64_t out_stride) {
  const __m256 minus_inf = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 tail_valid = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(lk - (lk8 - kLanes))), lane));
  for (int64_t i = 0; i < rows; ++i) {
    __m256 qs[D];
    for (int c = 0; c < D; ++c) qs[c] = _mm256_set1_ps(q[i * q_stride + c] * scale);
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
    for (int c = 0; c < D; ++c) out[i * out_stride + c] = horizontal_sum(acc[c]) * inverse;
  }
}

// The same with AVX-512: 16 keys a register, exp's 2^n through scalef, the padded tail masked.
// GCC 12's AVX-512 headers start unmasked operations from _mm512_undefined_ps (`__m512 __Y = __Y;`), which
// -Wmaybe-uninitialized reports at every inlined call: a false positive of the headers, silenced here only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
MLG_AVX512 inline __m512 exp_nonpositive16(__m512 x) {
  x = _mm512_max_ps(x, _mm512_set1_ps(kExpFloor));
  const __m512 n =
      _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(kLog2e)), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(kLn2High), x);
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(kLn2Low), r);
  __m512 p = _mm512_set1_ps(kTaylor[0]);
  for (size_t i = 1; i < std::size(kTaylor); ++i) p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(kTaylor[i]));
  return _mm512_scalef_ps(p, n);
}

template <int D>
MLG_AVX512 void attend_rows16(const float* q, int64_t q_stride, int64_t rows, const float* kt, const float* vt,
                              int64_t lk, int64_t lk16, float scale, float* logits, float* out, int64_t out_stride) {
  const __m512 minus_inf = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
  const int64_t tail = lk - (lk16 - 16);  // valid keys in the last register, 1..16
  const __mmask16 tail_valid = static_cast<__mmask16>(tail >= 16 ? 0xFFFF : (1u << tail) - 1u);
  for (int64_t i = 0; i < rows; ++i) {
    __m512 qs[D];
    for (int c = 0; c < D; ++c) qs[c] = _mm512_set1_ps(q[i * q_stride + c] * scale);
    __m512 running_max = minus_inf;
    for (int64_t j = 0; j < lk16; j += 16) {
      __m512 acc = _mm512_setzero_ps();
      for (int c = 0; c < D; ++c) acc = _mm512_fmadd_ps(qs[c], _mm512_loadu_ps(kt + c * lk16 + j), acc);
      if (j + 16 == lk16) acc = _mm512_mask_blend_ps(tail_valid, minus_inf, acc);  // padded keys weigh 0
      _mm512_storeu_ps(logits + j, acc);
      running_max = _mm512_max_ps(running_max, acc);
    }
    const __m512 max = _mm512_set1_ps(_mm512_reduce_max_ps(running_max));
    __m512 sum = _mm512_setzero_ps();
    __m512 acc[D];
    for (int c = 0; c < D; ++c) acc[c] = _mm512_setzero_ps();
    for (int64_t j = 0; j < lk16; j += 16) {
      const __m512 p = exp_nonpositive16(_mm512_sub_ps(_mm512_loadu_ps(logits + j), max));
      sum = _mm512_add_ps(sum, p);
      for (int c = 0; c < D; ++c) acc[c] = _mm512_fmadd_ps(p, _mm512_loadu_ps(vt + c * lk16 + j), acc[c]);
    }
    const float inverse = 1.0f / _mm512_reduce_add_ps(sum);
    for (int c = 0; c < D; ++c) out[i * out_stride + c] = _mm512_reduce_add_ps(acc[c]) * inverse;
  }
}
#pragma GCC diagnostic pop

#endif  // MLG_AVX2_KERNELS

bool g_avx512_allowed = true;  // tests switch it off to run the AVX2 path on an AVX-512 CPU

// One (item, head) of an N x H x L x d tensor whose last dimension is contiguous.
struct HeadLayout {
  const float* data;
  int64_t item_stride, head_stride, row_stride;
  const float* at(int64_t item, int64_t head) const { return data + item * item_stride + head * head_stride; }
};

HeadLayout layout_of(const torch::Tensor& t) {
  return {t.data_ptr<float>(), t.stride(0), t.stride(1), t.stride(2)};
}

// lk rows of d floats, row_stride apart -> [d x lk8] columns, zero padded.
void transpose_padded(const float* x, int64_t row_stride, int64_t lk, int64_t d, int64_t lk8, float* out) {
  std::fill(out, out + d * lk8, 0.0f);
  for (int64_t j = 0; j < lk; ++j) {
    for (int64_t c = 0; c < d; ++c) out[c * lk8 + j] = x[j * row_stride + c];
  }
}

// out: N x Lq x H x D contiguous, so that the caller's merge of the heads is a view.
template <int D>
void run_fused(const HeadLayout& q, const HeadLayout& k, const HeadLayout& v, int64_t items, int64_t heads,
               int64_t lq, int64_t lk, float* out) {
#if MLG_AVX2_KERNELS
  const bool wide = g_avx512_allowed && cpu_has_avx512f();
  const int64_t lk8 = round_up(lk, wide ? 16 : kLanes), blocks = (lq + kQueriesPerTask - 1) / kQueriesPerTask;
  const float scale = 1.0f / std::sqrt(static_cast<float>(D));
  at::parallel_for(0, items * heads * blocks, 1, [&](int64_t begin, int64_t end) {
    std::vector<float> kt(D * lk8), vt(D * lk8), logits(lk8);
    int64_t loaded = -1;  // the (item, head) whose keys are in kt/vt
    for (int64_t task = begin; task < end; ++task) {
      const int64_t pair = task / blocks, item = pair / heads, head = pair % heads;
      const int64_t first = (task % blocks) * kQueriesPerTask, rows = std::min(kQueriesPerTask, lq - first);
      if (pair != loaded) {
        transpose_padded(k.at(item, head), k.row_stride, lk, D, lk8, kt.data());
        transpose_padded(v.at(item, head), v.row_stride, lk, D, lk8, vt.data());
        loaded = pair;
      }
      float* o = out + ((item * lq + first) * heads + head) * D;
      const auto attend = wide ? attend_rows16<D> : attend_rows<D>;
      attend(q.at(item, head) + first * q.row_stride, q.row_stride, rows, kt.data(), vt.data(), lk, lk8, scale,
             logits.data(), o, heads * D);
    }
  });
#endif
}

}  // namespace

bool fused_cpu_attention_applies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
#if MLG_AVX2_KERNELS
  if (q.dim() != 4 || k.dim() != 4 || v.dim() != 4) return false;
  const auto d = q.size(-1);
  const bool width_ok = (d == 8 || d == 16 || d == 32) && k.size(-1) == d && v.size(-1) == d;
  const bool shapes_ok = k.size(0) == q.size(0) && v.sizes() == k.sizes() && k.size(1) == q.size(1) && k.size(2) > 0;
  return width_ok && shapes_ok && cpu_float_inference({q, k, v}) && cpu_has_avx2_fma();
#else
  return false;
#endif
}

torch::Tensor fused_cpu_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  TORCH_CHECK(fused_cpu_attention_applies(q, k, v), "fused_cpu_attention: unsupported tensors ", q.sizes(), " ",
              k.sizes(), " ", v.sizes());
  const int64_t n = q.size(0), heads = q.size(1), lq = q.size(2), lk = k.size(2), d = q.size(3);
  // Rows must be contiguous; anything else about the layout is read through strides.
  const auto rows = [](const torch::Tensor& t) { return t.stride(3) == 1 ? t : t.contiguous(); };
  const auto qc = rows(q), kc = rows(k), vc = rows(v);
  auto out = torch::empty({n, lq, heads, d}, q.options());
  add_flops(4.0 * static_cast<double>(n * heads * lq) * static_cast<double>(lk * d));  // QK^T and the weighted sum
  if (n * heads * lq > 0) {
    float* op = out.data_ptr<float>();
    const auto ql = layout_of(qc), kl = layout_of(kc), vl = layout_of(vc);
    if (d == 8) run_fused<8>(ql, kl, vl, n, heads, lq, lk, op);
    if (d == 16) run_fused<16>(ql, kl, vl, n, heads, lq, lk, op);
    if (d == 32) run_fused<32>(ql, kl, vl, n, heads, lq, lk, op);
  }
  return out.transpose(1, 2);  // N x H x Lq x d
}

bool single_query_cpu_attention_applies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  if (q.dim() != 4 || k.dim() != 4 || v.dim() != 4 || q.size(2) != 1) return false;
  const bool shapes_ok = k.size(0) == q.size(0) && v.size(0) == q.size(0) && k.size(1) == q.size(1) &&
                         v.size(1) == q.size(1) && k.size(3) == q.size(3) && v.size(2) == k.size(2) &&
                         k.size(2) >= 1 && k.size(2) <= kSingleQueryMaxKeys;
  return shapes_ok && cpu_float_inference({q, k, v});
}

torch::Tensor single_query_cpu_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  TORCH_CHECK(single_query_cpu_attention_applies(q, k, v), "single_query_cpu_attention: unsupported tensors ",
              q.sizes(), " ", k.sizes(), " ", v.sizes());
  const auto rows = [](const torch::Tensor& t) { return t.stride(3) == 1 ? t : t.contiguous(); };
  const auto qc = rows(q), kc = rows(k), vc = rows(v);
  const int64_t n = q.size(0), heads = q.size(1), lk = k.size(2), d = q.size(3), dv = v.size(3);
  auto out = torch::zeros({n, 1, heads, dv}, q.options());
  add_flops(2.0 * static_cast<double>(n * heads * lk) * static_cast<double>(d + dv));
  const auto ql = layout_of(qc), kl = layout_of(kc), vl = layout_of(vc);
  const float scale = 1.0f / std::sqrt(static_cast<float>(d));
  float* op = out.data_ptr<float>();
  at::parallel_for(0, n * heads, 1024, [&](int64_t begin, int64_t end) {
    float weights[kSingleQueryMaxKeys];
    for (int64_t i = begin; i < end; ++i) {  // i = (item, head)
      const int64_t item = i / heads, head = i % heads;
      const float *qp = ql.at(item, head), *kp = kl.at(item, head), *vp = vl.at(item, head);
      float max = -std::numeric_limits<float>::infinity();
      for (int64_t j = 0; j < lk; ++j) {
        float s = 0.0f;
        for (int64_t c = 0; c < d; ++c) s += qp[c] * kp[j * kl.row_stride + c];
        weights[j] = s * scale;
        max = std::max(max, weights[j]);
      }
      float sum = 0.0f;
      for (int64_t j = 0; j < lk; ++j) sum += (weights[j] = std::exp(weights[j] - max));
      float* o = op + i * dv;  // N x 1 x H x dv: row (item, head)
      for (int64_t j = 0; j < lk; ++j) {
        const float w = weights[j] / sum;
        for (int64_t c = 0; c < dv; ++c) o[c] += w * vp[j * vl.row_stride + c];
      }
    }
  });
  return out.transpose(1, 2);  // N x H x 1 x dv
}

namespace detail {
void allow_avx512_attention(bool allowed) { g_avx512_allowed = allowed; }
}  // namespace detail

}  // namespace mlg_stereo
