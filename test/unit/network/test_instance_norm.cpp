// The channels-last instance norm against libtorch's own instance_norm on the same values in NCHW order (the
// reference path, fp32), for the feature network's shapes, with and without the affine weights, from fp32 and
// bf16; and the module-level call falling back to the module where the kernel does not apply.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/network/ops/instance_norm.hpp"

namespace mlg_stereo {
namespace {

torch::Tensor reference(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b, double eps) {
  return torch::instance_norm(x.to(torch::kFloat32).contiguous(), w, b, {}, {}, true, 0.1, eps, false);
}

TEST(InstanceNorm, ChannelsLastKernelMatchesLibtorchsInstanceNorm) {
  torch::manual_seed(3);
  torch::InferenceMode guard;
  for (const auto& shape : {std::vector<int64_t>{2, 32, 30, 40}, {1, 48, 7, 9}, {2, 3, 5, 4}}) {
    // An offset mean and a spread far from 1: what the statistics must remove.
    const auto x = (torch::randn(shape) * 3.0 + 5.0).contiguous(at::MemoryFormat::ChannelsLast);
    const auto w = torch::rand({shape[1]}) + 0.5, b = torch::randn({shape[1]});
    for (const bool affine : {false, true}) {
      const auto weight = affine ? w : torch::Tensor(), bias = affine ? b : torch::Tensor();
      const auto fast = channels_last_instance_norm(x, weight, bias, 1e-5);
      EXPECT_TRUE(fast.is_contiguous(at::MemoryFormat::ChannelsLast));
      EXPECT_EQ(fast.scalar_type(), torch::kFloat32);
      EXPECT_LT((fast - reference(x, weight, bias, 1e-5)).abs().max().item<double>(), 2e-5) << shape[1] << affine;
      const auto x16 = x.to(torch::kBFloat16);  // the autocast's output: normalised from the bf16 values
      EXPECT_LT((channels_last_instance_norm(x16, weight, bias, 1e-5) - reference(x16, weight, bias, 1e-5))
                    .abs().max().item<double>(), 2e-5);
    }
  }
}

TEST(InstanceNorm, ModuleCallUsesTheModulesWeightsAndFallsBackWhereTheKernelDoesNotApply) {
  torch::manual_seed(4);
  torch::nn::InstanceNorm2d norm(torch::nn::InstanceNorm2dOptions(8).affine(true).eps(1e-3));
  {
    torch::NoGradGuard no_grad;
    norm->weight.uniform_(0.5, 2.0);
    norm->bias.uniform_(-1.0, 1.0);
  }
  const auto x = torch::randn({2, 8, 6, 10}) * 2.0 + 1.0;
  const auto expected = norm->forward(x).detach();
  {
    torch::InferenceMode guard;
    const auto cl = x.contiguous(at::MemoryFormat::ChannelsLast);
    EXPECT_LT((instance_norm_2d(norm, cl) - expected).abs().max().item<double>(), 2e-5);  // the kernel
    EXPECT_LT((instance_norm_2d(norm, x) - expected).abs().max().item<double>(), 1e-6);   // NCHW: the module
  }
  // Training: the module itself, so that gradients reach the weights.
  const auto y = instance_norm_2d(norm, x.contiguous(at::MemoryFormat::ChannelsLast));
  y.sum().backward();
  EXPECT_TRUE(norm->weight.grad().defined());
  EXPECT_THROW(channels_last_instance_norm(x, {}, {}, 1e-5), c10::Error);  // NCHW is not the kernel's
}

}  // namespace
}  // namespace mlg_stereo
