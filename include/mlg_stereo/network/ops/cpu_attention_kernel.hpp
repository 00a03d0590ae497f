// softmax(q kᵀ / √d) v on the CPU in one pass per query, for inference. The unfused path (three libtorch
// ops) writes every logit to memory, reads it back for the softmax and again for the weighted sum, and
// runs matrix products with an inner size of 8 (tiny's head width) far below their peak. Here each query's
// logits live in an L1-sized buffer, keys and values are read transposed so eight keys share one AVX2
// register, and the exponential is a vector polynomial. x86-64 with AVX2 and FMA only; head widths 8, 16, 32.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// True when fused_cpu_attention can run these tensors: N x H x L x d, float32 on the CPU, no gradient wanted,
// head widths of q, k and v equal and 8, 16 or 32, and a CPU with AVX2 and FMA.
bool fused_cpu_attention_applies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

// q: N x H x Lq x d, k, v: N x H x Lk x d -> N x H x Lq x d, equal to softmax(q kᵀ / √d) v within float
// rounding (the exponential's relative error is below 2e-7). Inputs are read through their strides (heads
// split by a transpose, q broadcast over N with stride 0: no copies); the result is a transposed view of
// N x Lq x H x d memory, so merging the heads afterwards is free. On a CPU with AVX-512F it takes 16 keys a
// register instead of 8 (the global sub-sampled attention at 640x480: about 1.6x faster).
torch::Tensor fused_cpu_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

namespace detail {
// Lets tests run the AVX2 path of fused_cpu_attention on an AVX-512 CPU (false), and back (true, the default).
void allow_avx512_attention(bool allowed);
}  // namespace detail

// One query per item against at most this many keys (the LGRU's guidance: a query per pixel against its
// GCV tokens, head width 4, where neither the fused kernel nor a matrix product fits): a plain loop per item
// and head. At 640x480 (19200 pixels, 4 heads, 4 tokens) libtorch's elementwise products and reductions
// took about 4.5 ms per LGRU iteration.
constexpr int64_t kSingleQueryMaxKeys = 64;

// True when single_query_cpu_attention can run these tensors: q N x H x 1 x d, k N x H x Lk x d,
// v N x H x Lk x dv with 1 <= Lk <= kSingleQueryMaxKeys, float32 on the CPU, no gradient wanted.
bool single_query_cpu_attention_applies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

// softmax(q kᵀ / √d) v for the tensors above -> N x H x 1 x dv (a transposed view of N x 1 x H x dv memory).
torch::Tensor single_query_cpu_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

}  // namespace mlg_stereo
