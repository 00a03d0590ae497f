#include "mlg_stereo/network/hourglass.hpp"

namespace mlg_stereo {
namespace {

BasicConv3dOptions conv3(int64_t in, int64_t out, int64_t stride = 1) {
  BasicConv3dOptions o;
  o.in_channels = in;
  o.out_channels = out;
  o.stride = stride;
  return o;
}

BasicConv3dOptions conv1x1(int64_t in, int64_t out) {
  auto o = conv3(in, out);
  o.kernel = 1;
  o.padding = 0;
  return o;
}

// ConvTranspose3d k4 s2 p1: exactly doubles D, H and W.
BasicConv3dOptions up(int64_t in, int64_t out, bool norm_and_activation = true) {
  auto o = conv3(in, out, 2);
  o.kernel = 4;
  o.padding = 1;
  o.transposed = true;
  o.norm_and_activation = norm_and_activation;
  return o;
}

// A stride-2 stage: halve the resolution and widen, then one more 3x3x3 conv.
torch::nn::Sequential down_stage(int64_t in, int64_t out) {
  return torch::nn::Sequential(BasicConv3d(conv3(in, out, 2)), BasicConv3d(conv3(out, out)));
}

// After concatenating the skip: 1x1x1 reduction to `out`, then two 3x3x3 convs.
torch::nn::Sequential aggregation(int64_t in, int64_t out) {
  return torch::nn::Sequential(BasicConv3d(conv1x1(in, out)), BasicConv3d(conv3(out, out)),
                               BasicConv3d(conv3(out, out)));
}

}  // namespace

HourglassImpl::HourglassImpl(int64_t channels, int64_t feature_channels) {
  const auto c2 = 2 * channels, c4 = 4 * channels, c6 = 6 * channels;
  conv1 = register_module("conv1", down_stage(channels, c2));
  conv2 = register_module("conv2", down_stage(c2, c4));
  conv3 = register_module("conv3", down_stage(c4, c6));
  conv3_up = register_module("conv3_up", BasicConv3d(up(c6, c4)));
  conv2_up = register_module("conv2_up", BasicConv3d(up(c4, c2)));
  conv1_up = register_module("conv1_up", BasicConv3d(up(c2, channels, false)));
  agg_0 = register_module("agg_0", aggregation(2 * c4, c4));
  agg_1 = register_module("agg_1", aggregation(2 * c2, c2));
  feature_att_8 = register_module("feature_att_8", FeatureAttention(c2, feature_channels));
  feature_att_16 = register_module("feature_att_16", FeatureAttention(c4, feature_channels));
  feature_att_32 = register_module("feature_att_32", FeatureAttention(c6, feature_channels));
  feature_att_up_16 = register_module("feature_att_up_16", FeatureAttention(c4, feature_channels));
  feature_att_up_8 = register_module("feature_att_up_8", FeatureAttention(c2, feature_channels));
}

torch::Tensor HourglassImpl::forward(const torch::Tensor& volume, const std::vector<torch::Tensor>& left) {
  TORCH_CHECK(left.size() == 4, "Hourglass: expected 4 left feature levels, got ", left.size());
  auto x8 = feature_att_8->forward(conv1->forward(volume), left[1]);   // B x 2G x D/2 x H/2 x W/2
  auto x16 = feature_att_16->forward(conv2->forward(x8), left[2]);     // B x 4G x D/4 x ..
  auto x32 = feature_att_32->forward(conv3->forward(x16), left[3]);    // B x 6G x D/8 x ..
  x16 = agg_0->forward(torch::cat({conv3_up->forward(x32), x16}, 1));  // B x 4G x D/4 x ..
  x16 = feature_att_up_16->forward(x16, left[2]);
  x8 = agg_1->forward(torch::cat({conv2_up->forward(x16), x8}, 1));    // B x 2G x D/2 x ..
  x8 = feature_att_up_8->forward(x8, left[1]);
  return conv1_up->forward(x8);                                        // B x G x D x H x W
}

}  // namespace mlg_stereo
