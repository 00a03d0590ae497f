#include "mlg_stereo/network/feature_fusion_network.hpp"

#include "mlg_stereo/network/ops/doubling_transposed_conv.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {
namespace {

nn::Conv2d project(int64_t in, int64_t out) { return nn::Conv2d(nn::Conv2dOptions(in, out, 1).bias(false)); }

nn::ConvTranspose2d up(int64_t c) {
  return nn::ConvTranspose2d(nn::ConvTranspose2dOptions(c, c, 2).stride(2).bias(false));
}

// Proj followed by `ups` transposed convolutions (x2 each), or by one stride-2 conv when ups < 0.
nn::Sequential branch(int64_t vit_dim, int64_t df, int ups) {
  nn::Sequential s(project(vit_dim, df));
  for (int i = 0; i < ups; ++i) s->push_back(up(df));
  if (ups < 0) s->push_back(nn::Conv2d(nn::Conv2dOptions(df, df, 3).stride(2).padding(1)));
  return s;
}

// branch(...)->forward(x), with its transposed convolutions through apply_transposed_conv2d (libtorch 1.13
// runs them through slow_conv_transpose2d on the CPU).
torch::Tensor forward_branch(nn::Sequential branch, torch::Tensor x) {
  for (auto& module : *branch) {
    if (auto deconv = std::dynamic_pointer_cast<nn::ConvTranspose2dImpl>(module.ptr())) {
      x = apply_transposed_conv2d(nn::ConvTranspose2d(deconv), x);
    } else {
      x = module.forward(x);
    }
  }
  return x;
}

}  // namespace

ResidualConvUnitImpl::ResidualConvUnitImpl(int64_t c) {
  conv1 = register_module("conv1", nn::Conv2d(nn::Conv2dOptions(c, c, 3).padding(1)));
  conv2 = register_module("conv2", nn::Conv2d(nn::Conv2dOptions(c, c, 3).padding(1)));
}

torch::Tensor ResidualConvUnitImpl::forward(const torch::Tensor& x) {
  return x + conv2->forward(torch::relu(conv1->forward(torch::relu(x))));
}

FeatureFusionNetworkImpl::FeatureFusionNetworkImpl(int64_t vit_dim, int64_t df) {
  // Earlier-block and finer-window features feed finer levels (table in 2.6).
  patch_branch = register_module("patch_branch", nn::ModuleList(branch(vit_dim, df, 2), branch(vit_dim, df, 1),
                                                               branch(vit_dim, df, 1), branch(vit_dim, df, 0)));
  global_branch = register_module("global_branch", nn::ModuleList(branch(vit_dim, df, 2), branch(vit_dim, df, 1),
                                                                 branch(vit_dim, df, 0), branch(vit_dim, df, -1)));
  merge = register_module("merge", nn::ModuleList());
  rcu_b = register_module("rcu_b", nn::ModuleList());
  out_conv = register_module("out_conv", nn::ModuleList());
  for (int i = 0; i < 4; ++i) {
    merge->push_back(nn::Conv2d(nn::Conv2dOptions(2 * df, df, 1)));
    rcu_b->push_back(ResidualConvUnit(df));
    out_conv->push_back(nn::Conv2d(nn::Conv2dOptions(df, df, 1)));
  }
  rcu_a = register_module("rcu_a", nn::ModuleList());
  upsample = register_module("upsample", nn::ModuleList());
  for (int i = 0; i < 3; ++i) {
    rcu_a->push_back(ResidualConvUnit(df));
    upsample->push_back(up(df));
  }
}

std::vector<torch::Tensor> FeatureFusionNetworkImpl::reassemble(const VitFeatures& f) {
  const std::array<torch::Tensor, 4> patch{{f.window_middle, f.window_last, f.half_middle, f.half_last}};
  std::vector<torch::Tensor> merged;
  for (size_t i = 0; i < 4; ++i) {
    auto a = forward_branch(nn::Sequential(patch_branch->ptr<nn::SequentialImpl>(i)), patch[i]);
    auto b = forward_branch(nn::Sequential(global_branch->ptr<nn::SequentialImpl>(i)), f.full_image[i]);
    merged.push_back(merge[i]->as<nn::Conv2dImpl>()->forward(torch::cat({a, b}, 1)));  // B x Df x H/s x W/s
  }
  return merged;
}

std::vector<torch::Tensor> FeatureFusionNetworkImpl::forward(const VitFeatures& features) {
  auto m = reassemble(features);
  std::vector<torch::Tensor> out(4);
  auto y = rcu_b[3]->as<ResidualConvUnitImpl>()->forward(m[3]);
  out[3] = out_conv[3]->as<nn::Conv2dImpl>()->forward(y);
  for (int i = 2; i >= 0; --i) {
    auto coarse = apply_transposed_conv2d(nn::ConvTranspose2d(upsample->ptr<nn::ConvTranspose2dImpl>(i)), out[i + 1]);
    y = rcu_b[i]->as<ResidualConvUnitImpl>()->forward(coarse + rcu_a[i]->as<ResidualConvUnitImpl>()->forward(m[i]));
    out[i] = out_conv[i]->as<nn::Conv2dImpl>()->forward(y);
  }
  return out;
}

}  // namespace mlg_stereo
