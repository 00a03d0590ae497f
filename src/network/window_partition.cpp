#include "mlg_stereo/network/window_partition.hpp"

#include <vector>

namespace F = torch::nn::functional;

namespace mlg_stereo {
namespace {

int64_t windows_along(int64_t n, int64_t window, int64_t stride) {
  if (n <= window) return 1;
  return (n - window + stride - 1) / stride + 1;
}

}  // namespace

WindowLayout make_window_layout(int64_t rows, int64_t cols, int64_t window, int64_t stride, int64_t patch) {
  TORCH_CHECK(rows > 0 && cols > 0 && stride > 0 && stride <= window && (window - stride) % 2 == 0,
              "window layout: bad grid ", rows, "x", cols, " window ", window, " stride ", stride);
  WindowLayout l;
  l.window = window;
  l.stride = stride;
  l.patch = patch;
  l.rows = rows;
  l.cols = cols;
  l.win_rows = windows_along(rows, window, stride);
  l.win_cols = windows_along(cols, window, stride);
  l.padded_rows = window + stride * (l.win_rows - 1);
  l.padded_cols = window + stride * (l.win_cols - 1);
  return l;
}

torch::Tensor split_windows(const torch::Tensor& image, const WindowLayout& l) {
  const auto p = l.patch, size = l.window * p;
  TORCH_CHECK(image.size(2) == l.rows * p && image.size(3) == l.cols * p, "split_windows: image ",
              image.sizes(), " does not match a ", l.rows, "x", l.cols, " token grid");
  auto padded = F::pad(image, F::PadFuncOptions({0, (l.padded_cols - l.cols) * p, 0, (l.padded_rows - l.rows) * p})
                                  .mode(torch::kReplicate));
  std::vector<torch::Tensor> windows;
  windows.reserve(l.count());
  for (int64_t j = 0; j < l.win_rows; ++j) {
    for (int64_t i = 0; i < l.win_cols; ++i) {
      windows.push_back(padded.slice(2, l.stride * p * j, l.stride * p * j + size)
                            .slice(3, l.stride * p * i, l.stride * p * i + size));
    }
  }
  // count x B x C x S x S -> (B*count) x C x S x S with the batch index outer.
  auto stacked = torch::stack(windows, 1);
  return stacked.reshape({image.size(0) * l.count(), image.size(1), size, size});
}

torch::Tensor merge_windows(const torch::Tensor& tokens, const WindowLayout& l) {
  const auto b = tokens.size(0) / l.count(), d = tokens.size(1), o = l.overlap_crop();
  TORCH_CHECK(tokens.size(0) == b * l.count() && tokens.size(2) == l.window && tokens.size(3) == l.window,
              "merge_windows: got ", tokens.sizes(), " for ", l.count(), " windows of ", l.window);
  auto grid = tokens.reshape({b, l.count(), d, l.window, l.window});
  std::vector<torch::Tensor> rows;
  for (int64_t j = 0; j < l.win_rows; ++j) {
    const int64_t top = j > 0 ? o : 0, bottom = l.window - (j < l.win_rows - 1 ? o : 0);
    std::vector<torch::Tensor> row;
    for (int64_t i = 0; i < l.win_cols; ++i) {
      const int64_t left = i > 0 ? o : 0, right = l.window - (i < l.win_cols - 1 ? o : 0);
      row.push_back(grid.select(1, j * l.win_cols + i).slice(2, top, bottom).slice(3, left, right));
    }
    rows.push_back(torch::cat(row, 3));
  }
  auto merged = torch::cat(rows, 2);  // B x D x padded_rows x padded_cols
  return merged.slice(2, 0, l.rows).slice(3, 0, l.cols);
}

}  // namespace mlg_stereo
