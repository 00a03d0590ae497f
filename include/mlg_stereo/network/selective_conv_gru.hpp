// Selective-Stereo's selective ConvGRU (architecture.md 5.2 step 6): a small-kernel and a large-kernel GRU
// branch on the same input, mixed per pixel by the spatial attention map A.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace mlg_stereo {

// The paper's context terms c_z, c_r, c_h (IGEV's context_zqr output), each B x Ch x H x W, shared by both
// branches. All undefined in the Selective-IGEV form, where the context is concatenated into x instead.
struct GruContextBias {
  torch::Tensor z;
  torch::Tensor r;
  torch::Tensor h;
};

// One branch: z = sigma(Conv_z([h; x]) + cz), r = sigma(Conv_r([h; x]) + cr),
// q = tanh(Conv_q([r h; x]) + ch), h' = (1 - z) h + z q. All convolutions (Ch + |x|) -> Ch, kernel k.
class ConvGruImpl : public torch::nn::Module {
 public:
  ConvGruImpl(int64_t hidden_dim, int64_t input_dim, int64_t kernel);
  // h: B x Ch x H x W, x: B x |x| x H x W -> B x Ch x H x W.
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& x, const GruContextBias& bias);
  // The same values with the convolutions split into h and x columns (what forward runs without grad mode).
  torch::Tensor forward_split(const torch::Tensor& h, const torch::Tensor& x, const GruContextBias& bias);

 private:
  int64_t padding_;  // kernel / 2: "same" size
  torch::nn::Conv2d convz_{nullptr};
  torch::nn::Conv2d convr_{nullptr};
  torch::nn::Conv2d convq_{nullptr};
};
TORCH_MODULE(ConvGru);

class SelectiveConvGruImpl : public torch::nn::Module {
 public:
  static constexpr int64_t kSmallKernel = 1;  // Selective-IGEV's kernels
  static constexpr int64_t kLargeKernel = 3;

  SelectiveConvGruImpl(int64_t hidden_dim, int64_t input_dim);
  // h: B x Ch x H x W, x: B x input_dim x H x W, attention A: B x 1 x H x W -> A h_s + (1 - A) h_l.
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& x, const torch::Tensor& attention,
                        const GruContextBias& bias);

 private:
  ConvGru small_gru_{nullptr};
  ConvGru large_gru_{nullptr};
};
TORCH_MODULE(SelectiveConvGru);

}  // namespace mlg_stereo
