// Matching volumes of the LGCV (architecture.md 3.2, 3.3): the group-wise all-pairs correlation GAPC, its
// first D4 disparities (the GWC volume of the local branch) and the all-pairs correlation APC.
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

struct CorrelationVolumes {
  // GAPC: B x G x W (disparity z) x H x W; the mean over each group's channels of f_l[x] * f_r[x - z],
  // 0 where x - z < 0.
  torch::Tensor group_all_pairs;
  // APC: B x H x W x W (target column x'); the plain sum over all channels of f_l[x] * f_r[x'].
  torch::Tensor all_pairs;
};

// left, right: B x C x H x W with C divisible by groups. Both volumes come from one batched matmul per block
// of rows (APC is the group sum before the mean); rows_per_block = 0 picks a block of about 16M elements, or,
// for inference on an AVX2 CPU, direct_correlation_volumes (cpu_volume_kernels.hpp, the same values).
CorrelationVolumes correlation_volumes(const torch::Tensor& left, const torch::Tensor& right, int64_t groups,
                                       int64_t rows_per_block = 0);

// The GWC volume: the first disparity_bins disparities of GAPC (a view, B x G x D x H x W).
torch::Tensor group_wise_correlation(const torch::Tensor& group_all_pairs, int64_t disparity_bins);

}  // namespace mlg_stereo
