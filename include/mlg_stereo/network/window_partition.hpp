// Splitting an image into overlapping ViT windows and merging the windows' token grids back
// (architecture.md 2.2 and 2.4, after DepthPro's split/merge).
#pragma once

#include <torch/torch.h>

namespace mlg_stereo {

struct WindowLayout {
  int64_t window = 16;     // tokens per window side (224 px)
  int64_t stride = 12;     // tokens between window starts
  int64_t patch = 14;      // pixels per token
  int64_t rows = 0, cols = 0;            // token grid of the image before padding
  int64_t win_rows = 1, win_cols = 1;    // windows per axis
  int64_t padded_rows = 0, padded_cols = 0;

  int64_t count() const { return win_rows * win_cols; }
  int64_t overlap_crop() const { return (window - stride) / 2; }
};

// Window count and padding for a rows x cols token grid.
WindowLayout make_window_layout(int64_t rows, int64_t cols, int64_t window, int64_t stride, int64_t patch);

// image: B x C x (rows*patch) x (cols*patch) -> (B*count) x C x (window*patch)^2, windows row-major per
// image (the batch index is the outer one). Bottom/right replicate padding.
torch::Tensor split_windows(const torch::Tensor& image, const WindowLayout& layout);

// tokens: (B*count) x D x window x window -> B x D x rows x cols. Each window gives up overlap_crop() tokens
// on every side that touches a neighbour; the padding is cropped at the end.
torch::Tensor merge_windows(const torch::Tensor& tokens, const WindowLayout& layout);

}  // namespace mlg_stereo
