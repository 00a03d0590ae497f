// Multi-head attention maths shared by every attention layer. libtorch 1.13 has no public
// scaled_dot_product_attention, 2.x has a fused one; this is the one place that chooses.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// q: N x Lq x (heads*dh), k: N x Lk x (heads*dh), v: N x Lk x (heads*dv) -> N x Lq x (heads*dv).
torch::Tensor multi_head_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                   int64_t heads);

// Same with q, k, v already split: N x heads x L x d. Through attention_kernels, or attention_in_blocks where
// the operator check (operator_check.hpp) found those wrong on this CPU.
torch::Tensor scaled_dot_product(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

// scaled_dot_product's kernels, unchecked: the project's fused CPU kernels for inference where they apply,
// else libtorch's fused attention (2.x) or the unfused path (1.13).
torch::Tensor attention_kernels(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

// Logits per block of the unfused path: about 4 MB of float32, so logits, softmax and the weighted sum of one
// block stay in a CPU core's cache instead of streaming through memory three times.
constexpr int64_t kAttentionBlockLogits = int64_t{1} << 20;

// softmax(q kᵀ / √d) v without a fused kernel, in blocks of at most max_logits logits (split along the
// leading dimension, then along the queries). q, k, v: N x ... x L x d with the same N.
torch::Tensor attention_in_blocks(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                  int64_t max_logits = kAttentionBlockLogits);

// Attention of the same L queries for every one of N items: q: L x (heads*dh), k: N x T x (heads*dh),
// v: N x T x (heads*dv) -> N x L x (heads*dv). Equal to multi_head_attention with q expanded over N.
torch::Tensor shared_query_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                     int64_t heads);

// The 1.13 path of the above, without the N x heads tiny matrix products that libtorch's bmm runs one by one:
// the logits of all items are one matrix product with a block-diagonal query matrix, and the weighted sum
// of the values runs in cache-sized blocks of items.
torch::Tensor shared_query_attention_in_blocks(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                               int64_t heads, int64_t max_elements = kAttentionBlockLogits);

}  // namespace mlg_stereo
