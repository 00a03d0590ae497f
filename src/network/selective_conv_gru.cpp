#include "mlg_stereo/network/selective_conv_gru.hpp"

namespace nn = torch::nn;

namespace mlg_stereo {

namespace {

// An undefined bias means the Selective-IGEV form, which has none.
torch::Tensor plus_bias(const torch::Tensor& t, const torch::Tensor& bias) {
  return bias.defined() ? t + bias : t;
}

}  // namespace

ConvGruImpl::ConvGruImpl(int64_t hidden_dim, int64_t input_dim, int64_t kernel) {
  auto make = [&] {
    return nn::Conv2d(nn::Conv2dOptions(hidden_dim + input_dim, hidden_dim, kernel).padding(kernel / 2));
  };
  convz_ = register_module("convz", make());
  convr_ = register_module("convr", make());
  convq_ = register_module("convq", make());
}

torch::Tensor ConvGruImpl::forward(const torch::Tensor& h, const torch::Tensor& x, const GruContextBias& bias) {
  auto hx = torch::cat({h, x}, 1);  // B x (Ch + |x|) x H x W
  auto z = torch::sigmoid(plus_bias(convz_(hx), bias.z));
  auto r = torch::sigmoid(plus_bias(convr_(hx), bias.r));
  auto q = torch::tanh(plus_bias(convq_(torch::cat({r * h, x}, 1)), bias.h));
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
