// The learned full-resolution refinement: its features against a brute-force warp and box means, its residual
// bound, the CPU kernel against the tensor path, the folded grid against libtorch's pixel_unshuffle, the in-place and bf16 inference paths against the fp32 training one, its options and
// model file round trips, and its shape errors (its training: test/unit/training/test_refinement_trainer.cpp).
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <stdexcept>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/full_resolution_refinement.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/weights/safetensors.hpp"
#include "../test_support.hpp"

namespace mlg_stereo {
namespace {

// right(x - d) along row y, linear, clamped to the row: the warp written out pixel by pixel.
float warped(const torch::Tensor& right, int64_t y, double x_src) {
  const int64_t w = right.size(3);
  const double x = std::min(std::max(x_src, 0.0), static_cast<double>(w - 1));
  const int64_t x0 = std::min(static_cast<int64_t>(std::floor(x)), w - 2);
  const double a = x - x0;
  return static_cast<float>((1 - a) * right[0][0][y][x0].item<float>() + a * right[0][0][y][x0 + 1].item<float>());
}

// Mean over the k x k window of f(y, x), pixels outside the image counting as 0 (a zero-padded box filter).
template <class Fn>
double box_mean(int64_t h, int64_t w, int64_t y, int64_t x, int64_t k, Fn f) {
  double sum = 0;
  for (int64_t dy = -k / 2; dy <= k / 2; ++dy) {
    for (int64_t dx = -k / 2; dx <= k / 2; ++dx) {
      const int64_t yy = y + dy, xx = x + dx;
      if (yy >= 0 && yy < h && xx >= 0 && xx < w) sum += f(yy, xx);
    }
  }
  return sum / (k * k);
}

TEST(FullResolutionRefinement, FeaturesMatchABruteForceWarpAndBoxMeans) {
  torch::manual_seed(3);
  const int64_t h = 6, w = 9, max_offset = 2;
  const auto left = torch::rand({1, 1, h, w}), right = torch::rand({1, 1, h, w});
  const auto disparity = torch::rand({1, 1, h, w}) * 6 - 1;  // some warps leave the image on both sides
  const auto f = refinement_features(left, right, disparity, max_offset);
  ASSERT_EQ(f.size(1), refinement_feature_channels(max_offset));
  ASSERT_EQ(f.size(1), 8);
  const auto d = [&](int64_t y, int64_t x) { return static_cast<double>(disparity[0][0][y][x].item<float>()); };
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      EXPECT_FLOAT_EQ(f[0][0][y][x].item<float>(), left[0][0][y][x].item<float>());
      EXPECT_NEAR(f[0][1][y][x].item<float>(), warped(right, y, x - d(y, x)), 1e-5);
      for (int64_t o = -max_offset; o <= max_offset; ++o) {
        const double cost = box_mean(h, w, y, x, 3, [&](int64_t yy, int64_t xx) {
          return std::abs(left[0][0][yy][xx].item<float>() - warped(right, yy, xx - d(yy, xx) - o));
        });
        EXPECT_NEAR(f[0][2 + o + max_offset][y][x].item<float>(), 10 * cost, 1e-4) << y << " " << x << " " << o;
      }
      const double deviation = d(y, x) - box_mean(h, w, y, x, 5, d);
      EXPECT_NEAR(f[0][7][y][x].item<float>(), std::min(std::max(deviation, -8.0), 8.0) / 8, 1e-5);
    }
  }
}

// The CPU kernel (float, no autograd) and the tensor path (any other input: here double) are two writings of one
// definition; two images, so the kernel's per-image planes are checked too, and disparities that leave the image.
TEST(FullResolutionRefinement, CpuKernelFeaturesEqualTheTensorPath) {
  torch::manual_seed(13);
  const int64_t h = 17, w = 40, max_offset = 4;
  const auto left = torch::rand({2, 1, h, w}), right = torch::rand({2, 1, h, w});
  const auto disparity = torch::rand({2, 1, h, w}) * 60 - 10;
  const auto kernel = refinement_features(left, right, disparity, max_offset);
  const auto tensor_path = refinement_features(left.to(torch::kFloat64), right.to(torch::kFloat64),
                                               disparity.to(torch::kFloat64), max_offset);
  ASSERT_EQ(kernel.scalar_type(), torch::kFloat32);
  ASSERT_EQ(tensor_path.scalar_type(), torch::kFloat64);
  EXPECT_LT((kernel.to(torch::kFloat64) - tensor_path).abs().max().item<double>(), 1e-4);
  EXPECT_GT((kernel[0] - kernel[1]).abs().max().item<double>(), 0.1);  // the two images' features differ
}

TEST(FullResolutionRefinement, ResidualIsBoundedAndNothingWhenTheLastLayerIsZero) {
  torch::manual_seed(4);
  FullResolutionRefinementOptions options;
  options.channels = 8;
  FullResolutionRefinement net(options);
  const auto left = torch::rand({2, 1, 16, 24}), right = torch::rand({2, 1, 16, 24});
  const auto disparity = torch::rand({2, 1, 16, 24}) * 10;
  torch::NoGradGuard no_grad;
  for (auto& p : net->named_parameters()) {
    if (p.key().rfind("out.", 0) == 0) p.value().zero_();
  }
  EXPECT_TRUE(torch::equal(net->forward(left, right, disparity), disparity));
  for (auto& p : net->parameters()) p.uniform_(-5, 5);  // saturates the tanh
  const auto residual = net->forward(left, right, disparity) - disparity;
  EXPECT_LE(residual.abs().max().item<double>(), options.max_residual + 1e-5);
  EXPECT_GT(residual.abs().max().item<double>(), 1.0);
}

TEST(FullResolutionRefinement, FoldedGridGivesEveryPixelItsOwnResidualAtAnySize) {
  torch::manual_seed(6);
  FullResolutionRefinementOptions options;
  options.channels = 8;
  options.fold = 2;
  FullResolutionRefinement net(options);
  const int64_t h = 13, w = 21;  // odd: the fold pads to 14 x 22 and crops back
  const auto f = refinement_features(torch::rand({1, 1, h, w}), torch::rand({1, 1, h, w}),
                                     torch::rand({1, 1, h, w}) * 4, options.max_offset);
  torch::NoGradGuard no_grad;
  const auto r = net->residual(f);
  ASSERT_EQ(r.sizes(), (std::vector<int64_t>{1, 1, h, w}));
  // The four pixels of one 2 x 2 cell share the coarse grid point but not their residual.
  const auto cell = r[0][0].slice(0, 4, 6).slice(1, 6, 8).flatten();
  EXPECT_GT((cell - cell[0]).abs().max().item<double>(), 1e-6) << cell;
}

// The folded grid written out with libtorch's own pad, pixel_unshuffle and pixel_shuffle around the module's
// layers: the channel order of the fold is the one the shipped weights were trained with.
TEST(FullResolutionRefinement, FoldIsLibtorchsPixelUnshuffle) {
  namespace F = torch::nn::functional;
  torch::manual_seed(14);
  FullResolutionRefinementOptions options;
  options.channels = 8;
  options.fold = 2;
  FullResolutionRefinement net(options);
  torch::NoGradGuard no_grad;
  std::map<std::string, torch::nn::Conv2d> conv;
  for (const auto& m : net->named_modules("", false)) {
    if (auto c = std::dynamic_pointer_cast<torch::nn::Conv2dImpl>(m.value())) conv.emplace(m.key(), torch::nn::Conv2d(c));
  }
  const auto leaky = [](const torch::Tensor& x) { return F::leaky_relu(x, F::LeakyReLUFuncOptions().negative_slope(0.2)); };
  for (const auto& size : {std::pair<int64_t, int64_t>{12, 18}, {13, 21}}) {
    const int64_t h = size.first, w = size.second;
    const auto f = refinement_features(torch::rand({1, 1, h, w}), torch::rand({1, 1, h, w}),
                                       torch::rand({1, 1, h, w}) * 4, options.max_offset);
    auto x = F::pad(f, F::PadFuncOptions({0, w % 2, 0, h % 2}).mode(torch::kReplicate));
    auto hidden = leaky(conv.at("inp")(F::pixel_unshuffle(x, 2)));
    for (int i = 0; i < 6; ++i) hidden = hidden + leaky(conv.at("blocks." + std::to_string(i))(hidden));
    const auto expected =
        options.max_residual * torch::tanh(F::pixel_shuffle(conv.at("out")(hidden), 2).slice(2, 0, h).slice(3, 0, w));
    const auto r = net->residual(f);
    EXPECT_LT((r - expected).abs().max().item<double>(), 1e-5) << h << "x" << w;
    EXPECT_GT(expected.abs().max().item<double>(), 1e-3);
  }
}

TEST(FullResolutionRefinement, InPlaceInferenceEqualsTheTrainingPath) {
  torch::manual_seed(7);
  FullResolutionRefinementOptions options;
  options.channels = 8;
  FullResolutionRefinement net(options);
  const auto f = refinement_features(torch::rand({1, 1, 20, 30}), torch::rand({1, 1, 20, 30}),
                                     torch::rand({1, 1, 20, 30}) * 4, options.max_offset);
  torch::Tensor reference, in_place;
  {
    torch::NoGradGuard no_grad;
    reference = net->residual(f);
  }
  {
    torch::InferenceMode guard;
    in_place = net->residual(f);
  }
  EXPECT_TRUE(torch::allclose(reference, in_place, 1e-5, 1e-6));
  EXPECT_GT(reference.abs().max().item<double>(), 1e-3);  // not trivially equal
}

// The mlg backend runs the convolutions in bf16 where its feature network does: the residual must stay a
// small fraction of a pixel from fp32's.
TEST(FullResolutionRefinement, Bf16ConvolutionsStayCloseToFp32) {
  torch::manual_seed(9);
  FullResolutionRefinementOptions options;
  options.channels = 16;
  FullResolutionRefinement net(options);
  const auto f = refinement_features(torch::rand({1, 1, 40, 60}), torch::rand({1, 1, 40, 60}),
                                     torch::rand({1, 1, 40, 60}) * 4, options.max_offset);
  torch::InferenceMode guard;
  const auto fp32 = net->residual(f);
  net->to(torch::kBFloat16);
  const auto bf16 = net->residual(f);
  EXPECT_EQ(bf16.scalar_type(), torch::kFloat32);  // the features' dtype
  const double mean = (bf16 - fp32).abs().mean().item<double>(), max = (bf16 - fp32).abs().max().item<double>();
  std::cout << "bf16 against fp32: mean " << mean << " px, max " << max << " px (residual up to "
            << fp32.abs().max().item<double>() << " px)\n";
  EXPECT_LT(mean, 0.02);
  EXPECT_LT(max, 0.1);
  EXPECT_GT(fp32.abs().max().item<double>(), 0.05);  // a residual to compare
}

TEST(FullResolutionRefinement, OptionsRoundTripAndBadValuesNameTheSource) {
  FullResolutionRefinementOptions o;
  o.channels = 24, o.fold = 3, o.max_offset = 2, o.max_residual = 2.5;
  const auto back = refinement_options_from_json(refinement_options_to_json(o), "here");
  EXPECT_EQ(back.channels, 24);
  EXPECT_EQ(back.fold, 3);
  EXPECT_EQ(back.max_offset, 2);
  EXPECT_DOUBLE_EQ(back.max_residual, 2.5);
  try {
    refinement_options_from_json(R"({"channels": 0, "fold": 2, "max_offset": 4, "max_residual": 4})", "m.safetensors");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("m.safetensors"), std::string::npos) << e.what();
  }
  EXPECT_THROW(refinement_options_from_json(R"({"channels": 8})", "m"), std::runtime_error);
}

TEST(FullResolutionRefinement, ModelFileCarriesItAndRefusesOrphanTensors) {
  const test::ScratchDir dir;
  auto model = create_model(load_builtin_config("tiny"), 1);
  FullResolutionRefinementOptions options;
  options.channels = 8;
  torch::manual_seed(8);
  FullResolutionRefinement refinement(options);
  const auto path = dir.file("with.safetensors");
  save_model(path, model, {}, refinement);
  const auto loaded = load_model(path);
  ASSERT_TRUE(loaded.refinement);
  EXPECT_EQ(loaded.refinement->options().channels, 8);
  const auto a = refinement->named_parameters(), b = loaded.refinement->named_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (const auto& item : a) EXPECT_TRUE(torch::equal(item.value(), b[item.key()])) << item.key();

  save_model(dir.file("without.safetensors"), model);
  EXPECT_FALSE(load_model(dir.file("without.safetensors")).refinement);

  auto file = load_safetensors(path);  // the tensors without the metadata that builds them
  file.metadata.erase(kMetaRefinement);
  save_safetensors(dir.file("orphan.safetensors"), file.tensors, file.metadata);
  try {
    load_model(dir.file("orphan.safetensors"));
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("orphan.safetensors"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(kMetaRefinement), std::string::npos) << e.what();
  }
}

// SGBM's disparity as inputs, element by element: the answer mask, and the clamped offset where it answered.
TEST(FullResolutionRefinement, SgbmFeaturesMarkAnswersAndClampTheOffset) {
  torch::manual_seed(21);
  const int64_t h = 5, w = 7;
  const auto disparity = torch::rand({1, 1, h, w}) * 30;
  auto sgbm = torch::rand({1, 1, h, w}) * 50 - 10;  // offsets beyond +-8 px on both sides
  sgbm[0][0][1][2] = std::nanf("");
  sgbm[0][0][4][6] = std::nanf("");
  const auto f = sgbm_features(disparity, sgbm);
  ASSERT_EQ(f.sizes(), (std::vector<int64_t>{1, 2, h, w}));
  int64_t clamped = 0;
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      const float s = sgbm[0][0][y][x].item<float>(), d = disparity[0][0][y][x].item<float>();
      const bool answered = !std::isnan(s);
      EXPECT_EQ(f[0][0][y][x].item<float>(), answered ? 1.0f : 0.0f) << y << " " << x;
      const double offset = answered ? std::min(std::max<double>(s - d, -8.0), 8.0) / 8 : 0.0;
      EXPECT_NEAR(f[0][1][y][x].item<float>(), offset, 1e-6) << y << " " << x;
      clamped += answered && std::abs(s - d) > 8;
    }
  }
  EXPECT_GT(clamped, 0);
  EXPECT_TRUE(torch::equal(sgbm_features(disparity, torch::Tensor()), torch::zeros({1, 2, h, w})));  // none ran
  EXPECT_THROW(sgbm_features(disparity, torch::zeros({1, 1, h, w + 1})), std::invalid_argument);
}

// With sgbm_input the refinement reads two more channels, and forward() passes the SGBM disparity to them; an
// absent one reads as "no answer anywhere". Without it the SGBM disparity is ignored.
TEST(FullResolutionRefinement, SgbmInputWidensTheInputAndReachesTheResidual) {
  FullResolutionRefinementOptions options;
  options.channels = 8;
  options.sgbm_input = true;
  EXPECT_EQ(refinement_input_channels(options), refinement_feature_channels(options.max_offset) + 2);
  torch::manual_seed(5);
  FullResolutionRefinement with(options);
  EXPECT_EQ(with->named_parameters()["inp.weight"].size(1), refinement_input_channels(options) * 4);
  const auto left = torch::rand({1, 1, 16, 24}), right = torch::rand({1, 1, 16, 24});
  const auto d = torch::rand({1, 1, 16, 24}) * 8, sgbm = d + 3;
  torch::NoGradGuard no_grad;
  const auto a = with->forward(left, right, d, sgbm), b = with->forward(left, right, d);
  EXPECT_GT((a - b).abs().max().item<float>(), 1e-4);
  const auto none = torch::full_like(d, std::nanf(""));
  EXPECT_TRUE(torch::allclose(with->forward(left, right, d, none), b));
  const auto features = refinement_input_features(options, left, right, d, sgbm);
  EXPECT_TRUE(torch::allclose(with->forward(left, right, d, sgbm), d + with->residual(features)));

  options.sgbm_input = false;
  FullResolutionRefinement without(options);
  EXPECT_TRUE(torch::equal(without->forward(left, right, d, sgbm), without->forward(left, right, d)));
}

TEST(FullResolutionRefinement, SgbmInputIsStoredAndOlderFilesReadWithoutIt) {
  FullResolutionRefinementOptions options;
  options.sgbm_input = true;
  EXPECT_TRUE(refinement_options_from_json(refinement_options_to_json(options), "m").sgbm_input);
  EXPECT_FALSE(refinement_options_from_json(R"({"channels": 8, "fold": 2, "max_offset": 4, "max_residual": 4})",
                                            "m").sgbm_input);
  options.sgbm_input = false;  // the key is left out, so the files and checkpoints written before it read the same
  EXPECT_EQ(refinement_options_to_json(options).find("sgbm_input"), std::string::npos);
}

TEST(FullResolutionRefinement, MismatchedShapesNameThemselves) {
  const auto a = torch::zeros({1, 1, 8, 8}), b = torch::zeros({1, 1, 8, 9});
  try {
    refinement_features(a, b, a, 4);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("[1 x 1 x 8 x 9]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(refinement_features(torch::zeros({8, 8}), torch::zeros({8, 8}), torch::zeros({8, 8}), 4),
               std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
