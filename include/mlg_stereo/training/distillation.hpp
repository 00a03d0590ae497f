// Distillation: a trained model (the teacher) supervises a lighter configuration of the same architecture (the
// student), on generated scenes and on real pairs without ground truth alike, since the teacher labels every
// pixel. The student can start from the teacher's own weights wherever its tensors fit inside them.
#pragma once

#include <cstdint>
#include <string>

#include "mlg_stereo/network/mlg_stereo_model.hpp"

namespace mlg_stereo {

struct WeightTransfer {
  int64_t copied = 0;  // tensors of the same name and shape
  int64_t sliced = 0;  // tensors no larger than the source's in any dimension: its leading block copied
  int64_t kept = 0;    // tensors without a fitting source (absent, larger, or another rank): left as they were
};

// Copies source's parameters and buffers into target under NoGradGuard (dtype and device converted), each
// either whole or its leading block. A lighter configuration starts from the teacher's weights this way.
WeightTransfer copy_overlapping_weights(MlgStereo& target, const MlgStereo& source);

// The teacher's disparity as a training target: B x 1 x H x W input px (eval mode, no gradient, `iterations`
// iterations at range max_disparity), and its mask of pixels to supervise (finite and within the range).
struct TeacherTarget {
  torch::Tensor disparity;
  torch::Tensor valid;  // B x 1 x H x W, 1 or 0, float
};
TeacherTarget teacher_target(MlgStereo& teacher, const torch::Tensor& left, const torch::Tensor& right,
                             int64_t iterations, int64_t max_disparity);

}  // namespace mlg_stereo
