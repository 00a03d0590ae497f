// softmax(q kᵀ / √d) v on the CPU in one pass per query, for inference. The unfused path (three libtorch
// ops) writes every logit to memory, reads it back for the softmax and again for the weighted sum, and
// runs matrix products with an inner size of 8 (tiny's head width) far below their peak. Here each query's
// logits live in an L1-sized buffer, keys and values are read transposed so eight keys share one AVX2
// register, and the exponential is a vector polynomial. x86-64 with AVX2 and FMA only; head widths 8, 16, 32.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// True when fused_cpu_attention can run these tensors: float32 on the CPU, no gradient wanted, head widths
// of q/k and v equal and 8, 16 or 32, and a CPU with AVX2 and FMA.
bool fused_cpu_attention_applies(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

// q: ... x Lq x d, k: ... x Lk x d, v: ... x Lk x d (same leading dims) -> ... x Lq x d, contiguous.
// Equal to softmax(q kᵀ / √d) v within float rounding (the exponential has a relative error below 2e-7).
torch::Tensor fused_cpu_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

}  // namespace mlg_stereo
