#include "mlg_stereo/network/selective_conv_gru.hpp"

#include "mlg_stereo/network/ops/cpu_features.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

namespace {

// An undefined bias means the Selective-IGEV form, which has none.
torch::Tensor plus_bias(const torch::Tensor& t, const torch::Tensor& bias) {
  return bias.defined() ? t + bias : t;
}

}  // namespace

ConvGruImpl::ConvGruImpl(int64_t hidden_dim, int64_t input_dim, int64_t kernel) : padding_(kernel / 2) {
  auto make = [&] {
    return nn::Conv2d(nn::Conv2dOptions(hidden_dim + input_dim, hidden_dim, kernel).padding(padding_));
  };
  convz_ = register_module("convz", make());
  convr_ = register_module("convr", make());
  convq_ = register_module("convq", make());
}

torch::Tensor ConvGruImpl::forward(const torch::Tensor& h, const torch::Tensor& x, const GruContextBias& bias) {
  // The split form is the CPU inference path; training and other devices keep the one-convolution form.
  if (cpu_float_inference({h, x})) return forward_split(h, x, bias);
  auto hx = torch::cat({h, x}, 1);  // B x (Ch + |x|) x H x W
  auto z = torch::sigmoid(plus_bias(convz_(hx), bias.z));
  auto r = torch::sigmoid(plus_bias(convr_(hx), bias.r));
  auto q = torch::tanh(plus_bias(convq_(torch::cat({r * h, x}, 1)), bias.h));
  return (1 - z) * h + z * q;
}

// The same GRU with each convolution split into its h and x columns: the x part of all three gates is one
// convolution (|x| -> 3 Ch), the h part of z and r another (Ch -> 2 Ch), so neither [h; x] nor [r h; x] is
// concatenated and the convolutions are wider. Measured at 120 x 160 (2 cores): tiny_fast's level-0 GRU
// (Ch 16, |x| 80) 3.9 + 9.8 -> 2.7 + 7.5 ms per iteration (1x1 + 3x3 branch), tiny's (32, 160) 12.8 + 30.0 ->
// 8.6 + 26.3 ms. Inference only, so that training keeps the plain form it was measured with.
torch::Tensor ConvGruImpl::forward_split(const torch::Tensor& h, const torch::Tensor& x, const GruContextBias& bias) {
  const int64_t ch = h.size(1), cx = x.size(1), padding = padding_;
  const auto x_part = [&](const nn::Conv2d& conv) { return conv->weight.narrow(1, ch, cx); };
  const auto h_part = [&](const nn::Conv2d& conv) { return conv->weight.narrow(1, 0, ch); };
  const auto gates_x = torch::conv2d(x, torch::cat({x_part(convz_), x_part(convr_), x_part(convq_)}),
                                     torch::cat({convz_->bias, convr_->bias, convq_->bias}), 1, padding);  // B x 3Ch
  const auto zr = gates_x.narrow(1, 0, 2 * ch) +
                  torch::conv2d(h, torch::cat({h_part(convz_), h_part(convr_)}), {}, 1, padding);  // B x 2Ch
  const auto z = torch::sigmoid(plus_bias(zr.narrow(1, 0, ch), bias.z));
  const auto r = torch::sigmoid(plus_bias(zr.narrow(1, ch, ch), bias.r));
  const auto q = torch::tanh(
      plus_bias(torch::conv2d(r * h, h_part(convq_), {}, 1, padding) + gates_x.narrow(1, 2 * ch, ch), bias.h));
  return (1 - z) * h + z * q;
}

SelectiveConvGruImpl::SelectiveConvGruImpl(int64_t hidden_dim, int64_t input_dim) {
  small_gru_ = register_module("small_gru", ConvGru(hidden_dim, input_dim, kSmallKernel));
  large_gru_ = register_module("large_gru", ConvGru(hidden_dim, input_dim, kLargeKernel));
}

torch::Tensor SelectiveConvGruImpl::forward(const torch::Tensor& h, const torch::Tensor& x,
                                            const torch::Tensor& attention, const GruContextBias& bias) {
  return attention * small_gru_(h, x, bias) + (1 - attention) * large_gru_(h, x, bias);
}

}  // namespace mlg_stereo
