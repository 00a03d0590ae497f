// Multi-head attention maths shared by every attention layer. libtorch 1.13 has no public
// scaled_dot_product_attention, 2.x has a fused one; this is the one place that chooses.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

// q: N x Lq x (heads*dh), k: N x Lk x (heads*dh), v: N x Lk x (heads*dv) -> N x Lq x (heads*dv).
torch::Tensor multi_head_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                   int64_t heads);

// Same with q, k, v already split: N x heads x L x d.
torch::Tensor scaled_dot_product(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);

}  // namespace mlg_stereo
