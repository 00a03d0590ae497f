// Learned full-resolution refinement (issue 20; docs/training.md, "A learned full-resolution refinement"):
// after the network, the band refinement and the SGBM fusion, a small convolutional network that sees the left
// image, the right image warped by the disparity, a narrow matching cost around it and the disparity's local
// deviation, and adds a bounded residual, as the refinements of StereoNet and HITNet do. The features are
// made at full resolution; the convolutions run on a grid `fold` times coarser with fold x fold pixels as
// channels (pixel unshuffle), and the residual comes back per pixel (pixel shuffle): full-resolution detail
// at a quarter of the cost for fold 2.
#pragma once

#include <cstdint>
#include <string>

#include <torch/torch.h>

namespace mlg_stereo {

struct FullResolutionRefinementOptions {
  int64_t channels = 32;      // of every hidden convolution
  int64_t fold = 2;           // pixels per side folded into channels before the convolutions (1 = none)
  int64_t max_offset = 4;     // the local cost spans offsets -max_offset..max_offset px around the disparity
  double max_residual = 4.0;  // px: the residual is max_residual * tanh(.)
  // SGBM's disparity as two more input channels (sgbm_features; issue 35, "edges where SGBM is right"): where
  // the two disagree the refinement can learn whom to trust from the images. Model files without the key: off.
  bool sgbm_input = false;
};

// The options as the model file's metadata stores them, and back; parsing throws std::runtime_error starting
// with `where` on a missing key or a value out of range.
std::string refinement_options_to_json(const FullResolutionRefinementOptions& options);
FullResolutionRefinementOptions refinement_options_from_json(const std::string& json, const std::string& where);

// Input channels of the refinement for a given max_offset: left, warped right, 2 * max_offset + 1 costs, deviation.
int64_t refinement_feature_channels(int64_t max_offset);
// All its input channels: refinement_features', then sgbm_features' where options.sgbm_input.
int64_t refinement_input_channels(const FullResolutionRefinementOptions& options);

// left, right: B x 1 x H x W grey in [0, 1]; disparity: B x 1 x H x W px, finite. Returns
// B x refinement_feature_channels(max_offset) x H x W: left; right at x - d (linear along the row, clamped to
// the image); for o = -max_offset..max_offset, 10 x the 3x3 mean of |left - right(x - d - o)|; and
// (d - its 5x5 mean) clamped to +-8 px, / 8.
torch::Tensor refinement_features(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& disparity,
                                  int64_t max_offset);
// disparity: B x 1 x H x W px, finite; sgbm: the same shape, px, NaN where SGBM gave no answer, or undefined
// (no SGBM ran: no answer anywhere). Returns B x 2 x H x W: 1 where SGBM answered else 0; and there
// (sgbm - disparity) clamped to +-8 px, / 8, else 0.
torch::Tensor sgbm_features(const torch::Tensor& disparity, const torch::Tensor& sgbm);
// What the refinement of these options reads: refinement_features, then sgbm_features where options.sgbm_input;
// B x refinement_input_channels(options) x H x W.
torch::Tensor refinement_input_features(const FullResolutionRefinementOptions& options, const torch::Tensor& left,
                                        const torch::Tensor& right, const torch::Tensor& disparity,
                                        const torch::Tensor& sgbm = {});

class FullResolutionRefinementImpl : public torch::nn::Module {
 public:
  explicit FullResolutionRefinementImpl(const FullResolutionRefinementOptions& options = {});
  // features (refinement_features, then sgbm_features where options().sgbm_input; any H x W) -> residual B x 1 x H x W px, |residual| < max_residual, in the
  // features' dtype; the convolutions run in the weights' dtype (bf16 weights: bf16 convolutions, 3.5x faster
  // than fp32 on AVX512-BF16 CPUs). Under torch::InferenceMode the activations are updated in place (fewer
  // fresh buffers: on this class of machine page faults on new allocations cost more than the convolutions).
  torch::Tensor residual(const torch::Tensor& features);
  // left, right, disparity as refinement_features, sgbm as sgbm_features (read only where options().sgbm_input)
  // -> the refined disparity B x 1 x H x W.
  torch::Tensor forward(const torch::Tensor& left, const torch::Tensor& right, const torch::Tensor& disparity,
                        const torch::Tensor& sgbm = {});

  const FullResolutionRefinementOptions& options() const { return options_; }

 private:
  FullResolutionRefinementOptions options_;
  torch::nn::Conv2d input_{nullptr};
  torch::nn::ModuleList blocks_;  // residual 3x3 convolutions, dilations 1, 2, 4, 8, 1, 1
  torch::nn::Conv2d output_{nullptr};
};
TORCH_MODULE(FullResolutionRefinement);

}  // namespace mlg_stereo
