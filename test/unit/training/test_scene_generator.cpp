// Scene generator: the right view is an exact re-rendering (warping it by the ground truth gives the left view
// back on visible pixels), occlusions are marked, samples are deterministic and disparities stay in range.
#include <algorithm>
#include <chrono>
#include <memory>
#include <ctime>
#include <iostream>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/training/scene_generator.hpp"

namespace mlg_stereo {
namespace {


std::vector<int64_t> sizes(const torch::Tensor& t) { return t.sizes().vec(); }

// Every test in this binary runs on one intra-op thread: on a busy shared machine OpenMP barriers make the
// generator's many small ops far slower with 2 threads than with 1 (22 s instead of 1.6 s for three samples).
class SingleThreadEnvironment : public ::testing::Environment {
 public:
  void SetUp() override { at::set_num_threads(1); }
};
::testing::Environment* const single_thread_environment =
    ::testing::AddGlobalTestEnvironment(new SingleThreadEnvironment);

// No photometric change, so the right view is an exact re-rendering of the scene. Textures are band-limited a
// little more than by default (6 px wavelength, 3 px edges) so that the tests' bilinear warp is itself accurate
// to well under 3 levels; at the defaults full-contrast 7-10 px stripes alone give bilinear errors of 4-5 levels.
SceneGeneratorOptions exact_options() {
  SceneGeneratorOptions o;
  o.height = 128;
  o.width = 256;
  o.max_disparity = 64;
  o.photometric = false;
  o.min_texture_wavelength = 6.0;
  o.min_edge_width = 3.0;
  return o;
}


// Bilinear sample of right [3, H, W] at (x - d, y); d: [1, H, W]. Columns outside [0, W-1] are clamped (the
// callers only look at pixels whose x - d lies inside).
torch::Tensor warp_right_to_left(const torch::Tensor& right, const torch::Tensor& disparity) {
  const int64_t w = right.size(2);
  const auto xs = (torch::arange(w, torch::kFloat).view({1, 1, w}) - disparity).clamp(0.0, w - 1.0);  // [1, H, W]
  const auto x0 = xs.floor().clamp_max(w - 2.0);
  const auto t = xs - x0;
  const auto i0 = x0.to(torch::kLong).expand_as(right);
  const auto a = right.gather(2, i0);
  const auto b = right.gather(2, i0 + 1);
  return a + (b - a) * t;
}

// [1, H, W] bool: valid pixels whose horizontal neighbours within 2 px are valid and show the same surface, so
// that the two right pixels bilinear warping reads show the surface point of the left pixel (with
// |dd/dx| <= 0.35 they come from within 1 / (1 - 0.35) < 2 px of it).
torch::Tensor interior_of_valid(const torch::Tensor& valid, const torch::Tensor& surface) {
  const int64_t w = valid.size(2);
  auto ok = valid > 0.5;
  for (int64_t k = 1; k <= 2; ++k) {
    const auto pair = (valid.narrow(2, 0, w - k) > 0.5) & (valid.narrow(2, k, w - k) > 0.5) &
                      (surface.narrow(2, 0, w - k) == surface.narrow(2, k, w - k));  // pixels x and x + k
    ok.narrow(2, 0, w - k).logical_and_(pair);
    ok.narrow(2, k, w - k).logical_and_(pair);
    ok.narrow(2, 0, k).fill_(false);
    ok.narrow(2, w - k, k).fill_(false);
  }
  return ok;
}

TEST(SceneGenerator, ShapesRangesAndTypes) {
  SceneGeneratorOptions o;  // defaults, photometric on
  SceneGenerator generator(o, 11);
  for (uint64_t i = 0; i < 3; ++i) {
    const auto s = generator.sample(i);
    ASSERT_EQ(sizes(s.left), (std::vector<int64_t>{3, 256, 512}));
    ASSERT_EQ(sizes(s.right), (std::vector<int64_t>{3, 256, 512}));
    ASSERT_EQ(sizes(s.disparity), (std::vector<int64_t>{1, 256, 512}));
    ASSERT_EQ(sizes(s.valid), (std::vector<int64_t>{1, 256, 512}));
    EXPECT_EQ(s.left.scalar_type(), torch::kFloat);
    EXPECT_GE(s.left.min().item<float>(), 0.f);
    EXPECT_LE(s.left.max().item<float>(), 255.f);
    EXPECT_GE(s.right.min().item<float>(), 0.f);
    EXPECT_LE(s.right.max().item<float>(), 255.f);
    EXPECT_TRUE(torch::isfinite(s.disparity).all().item<bool>());
    EXPECT_GE(s.disparity.min().item<float>(), o.min_disparity - 1e-4);
    EXPECT_LE(s.disparity.max().item<float>(), o.max_disparity + 1e-4);
    EXPECT_TRUE(((s.valid == 0) | (s.valid == 1)).all().item<bool>());
    EXPECT_GT(s.left.std().item<float>(), 5.f) << "sample " << i << " is nearly uniform";
    ASSERT_EQ(sizes(s.surface), (std::vector<int64_t>{1, 256, 512}));
    EXPECT_EQ(s.surface.scalar_type(), torch::kLong);
    EXPECT_GE(s.surface.min().item<int64_t>(), 0);
    EXPECT_LE(s.surface.max().item<int64_t>(), o.max_layers);
  }
}

// Mean and fraction below 3 levels of |bilinear warp of right - left| on interior valid pixels.
std::pair<float, float> warp_error(const StereoSample& s) {
  const auto interior = interior_of_valid(s.valid, s.surface).expand_as(s.left);  // [3, H, W]
  EXPECT_GT(interior.to(torch::kFloat).mean().item<float>(), 0.4f) << "too few interior pixels to judge";
  const auto error = (warp_right_to_left(s.right, s.disparity) - s.left).abs().masked_select(interior);
  return {error.mean().item<float>(), (error < 3.0f).to(torch::kFloat).mean().item<float>()};
}

TEST(SceneGenerator, WarpingRightByGroundTruthReproducesLeft) {
  SceneGenerator generator(exact_options(), 5);
  for (uint64_t i = 0; i < 8; ++i) {
    const auto [mean, within_3] = warp_error(generator.sample(i));
    EXPECT_LT(mean, 1.0f) << "sample " << i;
    EXPECT_GT(within_3, 0.99f) << "sample " << i;
  }
}

// The ground truth is exact to a fraction of a pixel (issue 35): the warp error, as a function of a shift added
// to the ground truth, is least at no shift, and the parabola through -0.25, 0, +0.25 px puts its minimum
// within 0.05 px of it; a quarter pixel off already raises the error by a fifth.
TEST(SceneGenerator, GroundTruthIsTheWarpErrorsMinimumToAFractionOfAPixel) {
  auto o = exact_options();
  o.slanted = false;  // fronto-parallel: a shift moves every pixel alike
  SceneGenerator generator(o, 7);
  for (uint64_t i = 0; i < 4; ++i) {
    const auto s = generator.sample(i);
    const auto interior = interior_of_valid(s.valid, s.surface).expand_as(s.left);
    const auto error_at = [&](double shift) {
      return (warp_right_to_left(s.right, s.disparity + shift) - s.left).abs().masked_select(interior)
          .mean().item<double>();
    };
    const double minus = error_at(-0.25), zero = error_at(0), plus = error_at(0.25);
    const double vertex = 0.25 * (minus - plus) / (2 * (minus - 2 * zero + plus));
    std::cout << "sample " << i << ": warp error " << minus << " / " << zero << " / " << plus
              << " levels at -0.25 / 0 / +0.25 px, minimum at " << vertex << " px\n";
    EXPECT_LT(std::abs(vertex), 0.05) << "sample " << i;
    EXPECT_GT(std::min(minus, plus), 1.2 * zero) << "sample " << i;
  }
}

// Default band limits: exact geometry, but sharper texture than bilinear warping reproduces everywhere.
TEST(SceneGenerator, WarpingWithDefaultTexturesIsClose) {
  auto o = exact_options();
  const SceneGeneratorOptions defaults;
  o.min_texture_wavelength = defaults.min_texture_wavelength;
  o.min_edge_width = defaults.min_edge_width;
  SceneGenerator generator(o, 5);
  for (uint64_t i = 0; i < 8; ++i) {
    const auto [mean, within_3] = warp_error(generator.sample(i));
    EXPECT_LT(mean, 1.0f) << "sample " << i;
    EXPECT_GT(within_3, 0.95f) << "sample " << i;
  }
}

// A bank of smooth random photos ([3, H, W] uint8): bilinear sampling of a band-limited image, so the warp
// check below has the same accuracy as for the procedural textures.
std::shared_ptr<const TextureBank> smooth_photo_bank(int count) {
  auto bank = std::make_shared<TextureBank>();
  torch::manual_seed(3);
  for (int i = 0; i < count; ++i) {
    auto small = torch::rand({1, 3, 12, 16}) * 255.0;
    auto photo = torch::nn::functional::interpolate(
        small, torch::nn::functional::InterpolateFuncOptions().size(std::vector<int64_t>{96, 128})
                   .mode(torch::kBilinear).align_corners(true));
    bank->images.push_back(photo.squeeze(0).round().clamp(0, 255).to(torch::kByte));
  }
  return bank;
}

SceneGeneratorOptions realistic_exact_options() {
  auto o = realistic_scene_options(exact_options());
  o.photos = smooth_photo_bank(4);
  o.low_light_probability = 0.0;  // photometric is off anyway; grey views would still be exact
  return o;
}

TEST(SceneGenerator, RealisticScenesWithPhotosStayExactReRenderings) {
  SceneGenerator generator(realistic_exact_options(), 21);
  for (uint64_t i = 0; i < 6; ++i) {
    const auto [mean, within_3] = warp_error(generator.sample(i));
    EXPECT_LT(mean, 1.0f) << "sample " << i;
    EXPECT_GT(within_3, 0.99f) << "sample " << i;
  }
}

// The ground plane: its surface's disparity increases row by row towards the bottom of the image.
TEST(SceneGenerator, GroundPlaneDisparityGrowsTowardsTheBottom) {
  auto o = realistic_exact_options();
  o.ground_probability = 1.0;
  o.min_layers = o.max_layers = 0;
  o.range_variation_probability = 0.0;
  SceneGenerator generator(o, 4);
  for (uint64_t i = 0; i < 4; ++i) {
    const auto s = generator.sample(i);
    const auto ground = s.surface[0] == 1;  // layer 1: the ground, drawn right after the back plane
    const int64_t h = s.disparity.size(1);
    ASSERT_TRUE(ground[h - 1].all().item<bool>()) << "sample " << i << ": the bottom row must be ground";
    const auto column = s.disparity[0].select(1, o.width / 2);          // [H]
    const auto on_ground = ground.select(1, o.width / 2);
    const auto d = column.masked_select(on_ground);
    ASSERT_GT(d.numel(), 4);
    EXPECT_TRUE((d.slice(0, 1) > d.slice(0, 0, -1)).all().item<bool>()) << "sample " << i;
  }
}

TEST(SceneGenerator, RealisticOptionsKeepTheRangeAndVaryIt) {
  auto o = realistic_exact_options();
  o.photometric = true;
  o.grey_probability = 1.0;
  SceneGenerator generator(o, 8);
  double smallest_max = o.max_disparity;
  for (uint64_t i = 0; i < 8; ++i) {
    const auto s = generator.sample(i);
    EXPECT_GE(s.disparity.min().item<float>(), o.min_disparity - 1e-4);
    EXPECT_LE(s.disparity.max().item<float>(), o.max_disparity + 1e-4);
    smallest_max = std::min<double>(smallest_max, s.disparity.max().item<float>());
    EXPECT_TRUE(torch::equal(s.left[0], s.left[1]) && torch::equal(s.left[1], s.left[2])) << "grey views";
  }
  EXPECT_LT(smallest_max, 0.8 * o.max_disparity) << "some scenes must use a smaller range";
}

TEST(SceneGenerator, RejectsMalformedPhotoBanks) {
  auto o = exact_options();
  auto bank = std::make_shared<TextureBank>();
  bank->images.push_back(torch::zeros({3, 8, 8}, torch::kByte));  // too small
  o.photos = bank;
  o.photo_probability = 0.5;
  EXPECT_THROW(SceneGenerator(o, 0), std::invalid_argument);
  o.photos.reset();
  o.ground_probability = 1.5;
  EXPECT_THROW(SceneGenerator(o, 0), std::invalid_argument);
}

TEST(SceneGenerator, OccludedPixelsAreMarked) {
  auto o = exact_options();
  o.min_layers = 3;
  SceneGenerator generator(o, 21);
  int with_occlusions = 0;
  for (uint64_t i = 0; i < 5; ++i) {
    const auto s = generator.sample(i);
    const int64_t w = s.disparity.size(2);
    const auto x_right = torch::arange(w, torch::kFloat).view({1, 1, w}) - s.disparity;
    const auto outside = x_right < 0;
    // Out of the right image: always 0.
    EXPECT_TRUE((s.valid.masked_select(outside) == 0).all().item<bool>()) << "sample " << i;
    const auto occluded = (s.valid == 0) & outside.logical_not();
    if (occluded.sum().item<int64_t>() < 20) continue;
    ++with_occlusions;
    // On occluded pixels the right view shows another surface: warping does not reproduce the left view.
    const auto error = (warp_right_to_left(s.right, s.disparity) - s.left).abs().mean(0, true);
    const auto valid_error = error.masked_select(s.valid > 0).mean().item<float>();
    const auto occluded_error = error.masked_select(occluded).mean().item<float>();
    EXPECT_GT(occluded_error, 4.0f * valid_error + 2.0f) << "sample " << i;
  }
  EXPECT_GE(with_occlusions, 4);
}

TEST(SceneGenerator, DeterministicPerIndex) {
  SceneGenerator a(exact_options(), 3);
  SceneGenerator b(exact_options(), 3);
  SceneGenerator other_seed(exact_options(), 4);
  const auto first = a.sample(7);
  const auto again = a.sample(7);
  const auto from_b = b.sample(7);
  for (const auto* s : {&again, &from_b}) {
    EXPECT_TRUE(torch::equal(first.left, s->left));
    EXPECT_TRUE(torch::equal(first.right, s->right));
    EXPECT_TRUE(torch::equal(first.disparity, s->disparity));
    EXPECT_TRUE(torch::equal(first.valid, s->valid));
  }
  EXPECT_FALSE(torch::equal(first.left, other_seed.sample(7).left));
  EXPECT_FALSE(torch::equal(first.left, a.sample(8).left));
  // next() walks the indices from 0.
  EXPECT_TRUE(torch::equal(a.next().disparity, b.sample(0).disparity));
  EXPECT_TRUE(torch::equal(a.next().disparity, b.sample(1).disparity));

  auto photometric = exact_options();
  photometric.photometric = true;
  EXPECT_TRUE(
      torch::equal(SceneGenerator(photometric, 9).sample(2).right, SceneGenerator(photometric, 9).sample(2).right));
}

TEST(SceneGenerator, FrontoParallelOnlyGivesPiecewiseConstantDisparity) {
  auto o = exact_options();
  o.slanted = false;
  o.curved = false;
  o.max_layers = 4;
  SceneGenerator generator(o, 2);
  for (uint64_t i = 0; i < 3; ++i) {
    const auto sorted = std::get<0>(generator.sample(i).disparity.flatten().sort());
    const int64_t n = sorted.numel();
    const int64_t levels = (sorted.narrow(0, 1, n - 1) != sorted.narrow(0, 0, n - 1)).sum().item<int64_t>() + 1;
    EXPECT_LE(levels, o.max_layers + 1) << "sample " << i;
  }
}

TEST(SceneGenerator, DisparityRangeFollowsOptions) {
  auto o = exact_options();
  o.min_disparity = 4;
  o.max_disparity = 20;
  SceneGenerator generator(o, 8);
  for (uint64_t i = 0; i < 4; ++i) {
    const auto d = generator.sample(i).disparity;
    EXPECT_GE(d.min().item<float>(), 4.f - 1e-4);
    EXPECT_LE(d.max().item<float>(), 20.f + 1e-4);
  }
}

TEST(SceneGenerator, RejectsInconsistentOptions) {
  auto o = exact_options();
  o.max_disparity = o.min_disparity;
  EXPECT_THROW(SceneGenerator(o, 0), std::invalid_argument);
  o = exact_options();
  o.min_layers = 5;
  o.max_layers = 2;
  EXPECT_THROW(SceneGenerator(o, 0), std::invalid_argument);
  o = exact_options();
  o.max_horizontal_slope = 1.0;
  EXPECT_THROW(SceneGenerator(o, 0), std::invalid_argument);
}

// Speed of a default 256x512 sample (photometric on) on one intra-op thread (see SingleThreadEnvironment). CPU
// time is what the target (well under 1 s) is about; wall time is printed too but depends on the machine's load.
TEST(SceneGenerator, SpeedOfDefaultSample) {
  SceneGenerator generator(SceneGeneratorOptions{}, 1);
  generator.sample(0);  // warm-up
  const int n = 5;
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  for (int i = 1; i <= n; ++i) generator.sample(static_cast<uint64_t>(i));
  const double cpu_ms = 1000.0 * static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC / n;
  const double wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / n;
  std::cout << "[ timing ] 256x512 sample, 1 thread: " << cpu_ms << " ms CPU, " << wall_ms << " ms wall\n";
  RecordProperty("cpu_ms_per_sample", std::to_string(cpu_ms));
  EXPECT_LT(cpu_ms, 1000.0);
}

// A moving camera (sample_in_motion): frame 0 is the still scene; each frame stays an exact re-rendering (the
// right view warped by the ground truth reproduces the left); with a pure pan of 3 px a frame, every
// foreground surface (labels above the back plane and ground) moves by exactly 3 px a frame.
TEST(SceneGenerator, MovingCameraFramesAreExactAndMoveByThePan) {
  auto o = exact_options();
  o.ground_probability = 0;  // the back plane is the only background layer (label 0)
  SceneGenerator generator(o, 31);
  CameraMotion pan;
  pan.pan_px = 3;
  for (uint64_t i = 0; i < 3; ++i) {
    const auto still = generator.sample(i);
    const auto frame0 = generator.sample_in_motion(i, 0, pan);
    EXPECT_TRUE(torch::equal(still.left, frame0.left) && torch::equal(still.disparity, frame0.disparity)) << i;
    const auto frame2 = generator.sample_in_motion(i, 2, pan);
    const auto [mean, within_3] = warp_error(frame2);
    EXPECT_LT(mean, 1.0f) << "scene " << i;
    EXPECT_GT(within_3, 0.99f) << "scene " << i;
    // Frame 2 at x shows what frame 0 showed at x - 6 where foreground surfaces are in front in both (the
    // static back plane, slanted or curved, may cover a moving surface in one frame and not in the other).
    const int64_t w = o.width, s = 6;
    const auto moved = frame2.surface.narrow(2, s, w - s), before = still.surface.narrow(2, 0, w - s);
    const auto foreground = (moved > 0) & (before > 0);
    const auto count = foreground.sum().item<int64_t>();
    ASSERT_GT(count, 500) << "scene " << i << " has too little foreground";
    const auto same = foreground & (moved == before);
    EXPECT_GT(same.sum().item<int64_t>(), 0.99 * count) << i;
    const auto d_moved = frame2.disparity.narrow(2, s, w - s).masked_select(same);
    const auto d_before = still.disparity.narrow(2, 0, w - s).masked_select(same);
    EXPECT_LT((d_moved - d_before).abs().max().item<float>(), 1e-3f) << i;
    // The back plane keeps its disparity: it is the same surface, its texture scrolled.
    const auto back = (frame2.surface == 0) & (still.surface == 0);
    EXPECT_TRUE(torch::allclose(frame2.disparity.masked_select(back), still.disparity.masked_select(back)));
    EXPECT_FALSE(torch::equal(frame2.left, still.left));
  }
  // A sideways translation moves near surfaces more than far ones: disparity d moves by lateral * d a frame.
  CameraMotion lateral;
  lateral.lateral = 0.05;
  const auto [mean, within_3] = warp_error(generator.sample_in_motion(0, 4, lateral));
  EXPECT_LT(mean, 1.0f);
  EXPECT_GT(within_3, 0.99f);
}

}  // namespace
}  // namespace mlg_stereo
