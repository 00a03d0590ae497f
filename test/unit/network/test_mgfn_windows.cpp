// Window split/merge of the MGFN (architecture.md 2.2, 2.4) against the design's window counts and an exact
// round trip: per-window token grids merged back must equal the token grid of the whole image.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/network/window_partition.hpp"

namespace F = torch::nn::functional;
using namespace mlg_stereo;

TEST(MgfnWindows, CountsMatchTheSpecTable) {
  // 640x480: 1/16 grid 30x40 -> N0 = 9 (3x3); 1/32 grid 15x20 -> N1 = 2 (1x2).
  auto full = make_window_layout(30, 40, 16, 12, 14);
  EXPECT_EQ(full.win_rows, 3);
  EXPECT_EQ(full.win_cols, 3);
  auto half = make_window_layout(15, 20, 16, 8, 14);
  EXPECT_EQ(half.count(), 2);
  // 1920x1088: 68x120 -> 60 (6x10); 34x60 -> 28 (4x7).
  EXPECT_EQ(make_window_layout(68, 120, 16, 12, 14).count(), 60);
  EXPECT_EQ(make_window_layout(34, 60, 16, 8, 14).count(), 28);
  // Padded size n_p = 16 + t (k - 1).
  EXPECT_EQ(full.padded_rows, 16 + 12 * 2);
  EXPECT_EQ(make_window_layout(4, 4, 16, 12, 14).padded_rows, 16);  // smaller than one window
}

// Token grid of an image: mean over each 14x14 patch, the simplest "encoder" that is exactly local.
static torch::Tensor tokens_of(const torch::Tensor& image) { return F::avg_pool2d(image, F::AvgPool2dFuncOptions(14)); }

static void expect_round_trip(int64_t rows, int64_t cols, int64_t stride) {
  torch::manual_seed(rows * 100 + cols);
  auto image = torch::rand({2, 3, rows * 14, cols * 14}, torch::kFloat64);
  auto layout = make_window_layout(rows, cols, 16, stride, 14);
  auto windows = split_windows(image, layout);
  ASSERT_EQ(windows.size(0), 2 * layout.count());
  ASSERT_EQ(windows.size(2), 224);
  auto merged = merge_windows(tokens_of(windows), layout);
  ASSERT_EQ(merged.sizes(), (std::vector<int64_t>{2, 3, rows, cols}));
  EXPECT_TRUE(torch::equal(merged, tokens_of(image))) << rows << "x" << cols << " stride " << stride;
}

TEST(MgfnWindows, SplitMergeIsAnExactRoundTrip) {
  expect_round_trip(30, 40, 12);  // 640x480 full resolution
  expect_round_trip(15, 20, 8);   // 640x480 half resolution
  expect_round_trip(17, 29, 12);  // odd grids needing padding
  expect_round_trip(5, 7, 8);     // smaller than one window
  expect_round_trip(34, 60, 8);
}

TEST(MgfnWindows, WindowsAreRowMajorAndStartAtTheStride) {
  auto image = torch::arange(40 * 14, torch::kFloat32).view({1, 1, 1, 40 * 14}).expand({1, 1, 30 * 14, 40 * 14}).contiguous();
  auto layout = make_window_layout(30, 40, 16, 12, 14);
  auto windows = split_windows(image, layout);
  // Window (j=0, i=1) starts at column 14 * 12 * 1.
  EXPECT_EQ(windows[1][0][0][0].item<float>(), 14 * 12);
  EXPECT_EQ(windows[4][0][0][0].item<float>(), 14 * 12);  // (j=1, i=1)
}
