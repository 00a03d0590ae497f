#include "mlg_stereo/network/local_global_recurrent_unit.hpp"

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace mlg_stereo {

namespace {

// IGEV pool2x: one level coarser, ceil(n / 2) for any n.
torch::Tensor pool2x(const torch::Tensor& x) {
  return F::avg_pool2d(x, F::AvgPool2dFuncOptions(3).stride(2).padding(1));
}

// IGEV interp: bilinear resize of x to the spatial size of dest.
torch::Tensor interp(const torch::Tensor& x, const torch::Tensor& dest) {
  return F::interpolate(x, F::InterpolateFuncOptions()
                               .size(std::vector<int64_t>{dest.size(2), dest.size(3)})
                               .mode(torch::kBilinear)
                               .align_corners(true));
}

}  // namespace

LocalGlobalRecurrentUnitImpl::LocalGlobalRecurrentUnitImpl(const ModelConfig& config) : config_(config) {
  const int64_t ch = config.hidden_dim;
  // Concatenating the context widens every GRU input by Ch (Selective-IGEV form).
  const int64_t extra = config.gru_context_bias ? 0 : ch;
  guidance_ = register_module("guidance", GlobalGuidance(config));
  motion_encoder_ = register_module("motion_encoder", MotionEncoder(config));
  gru04_ = register_module("gru04", SelectiveConvGru(ch, config.motion_dim + ch + extra));
  gru08_ = register_module("gru08", SelectiveConvGru(ch, 2 * ch + extra));
  gru16_ = register_module("gru16", SelectiveConvGru(ch, ch + extra));
  if (config.gru_context_bias) {
    context_zqr_ = register_module("context_zqr", nn::ModuleList());
    for (int64_t i = 0; i < kLevels; ++i) {
      context_zqr_->push_back(nn::Conv2d(nn::Conv2dOptions(ch, 3 * ch, 3).padding(1)));
    }
  }
  cam_ = register_module("cam", ChannelAttentionEnhancement(ch));
  sam_ = register_module("sam", SpatialAttentionExtractor());
  disparity_head_ = register_module("disparity_head", DisparityHead(ch, config.head_dim));
  upsampler_ = register_module("upsampler", DisparityUpsampler(ch));
}

LgruState LocalGlobalRecurrentUnitImpl::prepare(const std::vector<torch::Tensor>& context_features,
                                                const torch::Tensor& global_cost_volume) {
  TORCH_CHECK(static_cast<int64_t>(context_features.size()) == kLevels, "LGRU: expected ", kLevels,
              " context levels, got ", context_features.size());
  const int64_t ch = config_.hidden_dim;
  LgruState state;
  for (int64_t i = 0; i < kLevels; ++i) {
    const auto& features = context_features[static_cast<size_t>(i)];
    TORCH_CHECK(features.dim() == 4 && features.size(1) == 2 * ch, "LGRU: context level ", i, " must be B x ",
                2 * ch, " x H x W, got ", features.sizes());
    state.hidden.push_back(torch::tanh(features.narrow(1, 0, ch)));
    auto context = torch::relu(features.narrow(1, ch, ch));  // B x Ch x H/s x W/s
    context = cam_(context) * context;
    state.attention.push_back(sam_(context));
    if (config_.gru_context_bias) {
      auto zqr = context_zqr_[static_cast<size_t>(i)]->as<nn::Conv2d>()->forward(context).chunk(3, 1);
      state.biases.push_back({zqr[0], zqr[1], zqr[2]});
    } else {
      state.context.push_back(context);
    }
  }
  state.memory = guidance_->keys_values(global_cost_volume);
  return state;
}

torch::Tensor LocalGlobalRecurrentUnitImpl::iterate(LgruState& state, const CombinedGeometryVolume& volume,
                                                    const torch::Tensor& disparity) {
  auto d = disparity.detach();
  return iterate_with_lookup(state, lookup_combined_volume(volume, d, config_.radius), d);
}

torch::Tensor LocalGlobalRecurrentUnitImpl::iterate_with_lookup(LgruState& state, const torch::Tensor& lookup,
                                                                const torch::Tensor& disparity) {
  TORCH_CHECK(lookup.size(1) == config_.lookup_channels(), "LGRU: lookup has ", lookup.size(1),
              " channels, expected ", config_.lookup_channels());
  auto d = disparity.detach();
  auto& h = state.hidden;
  // Coarse to fine, each level seeing its neighbours' latest state (IGEV order).
  h[2] = gru16_(h[2], gru_input(state, 2, {pool2x(h[1])}), state.attention[2], bias(state, 2));
  h[1] = gru08_(h[1], gru_input(state, 1, {pool2x(h[0]), interp(h[2], h[1])}), state.attention[1], bias(state, 1));
  auto guidance = guidance_(lookup, d, state.memory);            // B x Cq x H4 x W4
  auto motion = motion_encoder_(guidance, lookup, d);            // B x motion_dim x H4 x W4
  h[0] = gru04_(h[0], gru_input(state, 0, {motion, interp(h[1], h[0])}), state.attention[0], bias(state, 0));
  return d + disparity_head_(h[0]);
}

torch::Tensor LocalGlobalRecurrentUnitImpl::upsample(const LgruState& state, const torch::Tensor& disparity,
                                                     const torch::Tensor& stem2x) {
  return upsampler_(state.hidden[0], disparity, stem2x);
}

torch::Tensor LocalGlobalRecurrentUnitImpl::gru_input(const LgruState& state, int64_t level,
                                                      std::vector<torch::Tensor> inputs) const {
  if (!config_.gru_context_bias) {
    inputs.insert(inputs.begin(), state.context[static_cast<size_t>(level)]);
  }
  return torch::cat(inputs, 1);
}

GruContextBias LocalGlobalRecurrentUnitImpl::bias(const LgruState& state, int64_t level) const {
  return config_.gru_context_bias ? state.biases[static_cast<size_t>(level)] : GruContextBias{};
}

}  // namespace mlg_stereo
