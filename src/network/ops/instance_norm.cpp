#include "mlg_stereo/network/ops/instance_norm.hpp"

#include <ATen/Parallel.h>

#include <algorithm>
#include <vector>

namespace mlg_stereo {
namespace {

float as_float(float v) { return v; }
float as_float(c10::BFloat16 v) { return static_cast<float>(v); }

// Pixel chunks per image: enough tasks for the threads, each long enough to pay for its partial sums.
int64_t chunks_for(int64_t pixels) { return std::clamp<int64_t>(pixels / 2048, 1, 16); }

// Per image and channel: mean and 1 / sqrt(var + eps) (biased variance, as instance_norm), from sums in
// double (no cancellation at these sizes).
template <typename T>
void statistics(const T* x, int64_t n, int64_t c, int64_t pixels, double eps, std::vector<float>& mean,
                std::vector<float>& inverse_std) {
  const int64_t chunks = chunks_for(pixels);
  std::vector<double> partial(static_cast<size_t>(n * chunks * 2 * c), 0.0);  // [task][sum | squares][c]
  at::parallel_for(0, n * chunks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t task = begin; task < end; ++task) {
      const int64_t image = task / chunks, chunk = task % chunks;
      const int64_t from = pixels * chunk / chunks, to = pixels * (chunk + 1) / chunks;
      double* sum = &partial[static_cast<size_t>(task * 2 * c)];
      double* squares = sum + c;
      for (int64_t p = from; p < to; ++p) {
        const T* row = x + (image * pixels + p) * c;  // channels-last: a pixel's C values are adjacent
        for (int64_t k = 0; k < c; ++k) {
          const double v = as_float(row[k]);
          sum[k] += v;
          squares[k] += v * v;
        }
      }
    }
  });
  mean.assign(static_cast<size_t>(n * c), 0.0f);
  inverse_std.assign(static_cast<size_t>(n * c), 0.0f);
  for (int64_t image = 0; image < n; ++image) {
    for (int64_t k = 0; k < c; ++k) {
      double sum = 0, squares = 0;
      for (int64_t chunk = 0; chunk < chunks; ++chunk) {
        const double* part = &partial[static_cast<size_t>((image * chunks + chunk) * 2 * c)];
        sum += part[k];
        squares += part[c + k];
      }
      const double m = sum / static_cast<double>(pixels);
      const double var = std::max(0.0, squares / static_cast<double>(pixels) - m * m);
      mean[static_cast<size_t>(image * c + k)] = static_cast<float>(m);
      inverse_std[static_cast<size_t>(image * c + k)] = static_cast<float>(1.0 / std::sqrt(var + eps));
    }
  }
}

template <typename T>
torch::Tensor normalise(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias, double eps) {
  const int64_t n = x.size(0), c = x.size(1), pixels = x.size(2) * x.size(3);
  const T* in = x.data_ptr<T>();
  std::vector<float> mean, inverse_std;
  statistics(in, n, c, pixels, eps, mean, inverse_std);
  // y = (x - mean) * inverse_std * weight + bias = x * scale + shift, per image and channel.
  std::vector<float> scale(static_cast<size_t>(n * c)), shift(static_cast<size_t>(n * c));
  const float* w = weight.defined() ? weight.data_ptr<float>() : nullptr;
  const float* b = bias.defined() ? bias.data_ptr<float>() : nullptr;
  for (int64_t i = 0; i < n * c; ++i) {
    const int64_t k = i % c;
    scale[i] = inverse_std[i] * (w ? w[k] : 1.0f);
    shift[i] = (b ? b[k] : 0.0f) - mean[i] * scale[i];
  }
  auto out = torch::empty({n, c, x.size(2), x.size(3)},
                          torch::TensorOptions().dtype(torch::kFloat32).memory_format(at::MemoryFormat::ChannelsLast));
  float* o = out.data_ptr<float>();
  const int64_t chunks = chunks_for(pixels);
  at::parallel_for(0, n * chunks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t task = begin; task < end; ++task) {
      const int64_t image = task / chunks, chunk = task % chunks;
      const float* s = &scale[static_cast<size_t>(image * c)];
      const float* t = &shift[static_cast<size_t>(image * c)];
      for (int64_t p = pixels * chunk / chunks; p < pixels * (chunk + 1) / chunks; ++p) {
        const T* row = in + (image * pixels + p) * c;
        float* out_row = o + (image * pixels + p) * c;
        for (int64_t k = 0; k < c; ++k) out_row[k] = as_float(row[k]) * s[k] + t[k];
      }
    }
  });
  return out;
}

bool kernel_applies(const torch::Tensor& x) {
  return x.dim() == 4 && x.is_cpu() && (x.scalar_type() == torch::kFloat32 || x.scalar_type() == torch::kBFloat16) &&
         x.is_contiguous(at::MemoryFormat::ChannelsLast) && !(torch::GradMode::is_enabled() && x.requires_grad()) &&
         x.size(2) * x.size(3) > 1;
}

}  // namespace

torch::Tensor channels_last_instance_norm(const torch::Tensor& x, const torch::Tensor& weight,
                                          const torch::Tensor& bias, double eps) {
  TORCH_CHECK(kernel_applies(x), "channels_last_instance_norm: expects a channels-last B x C x H x W float or bf16 ",
              "CPU tensor without a gradient, got ", x.sizes(), " ", x.scalar_type());
  for (const auto* t : {&weight, &bias}) {
    TORCH_CHECK(!t->defined() || (t->is_cpu() && t->scalar_type() == torch::kFloat32 && t->numel() == x.size(1) &&
                                  t->is_contiguous()),
                "channels_last_instance_norm: weight and bias must be ", x.size(1), " contiguous CPU floats");
  }
  return x.scalar_type() == torch::kFloat32 ? normalise<float>(x, weight, bias, eps)
                                            : normalise<c10::BFloat16>(x, weight, bias, eps);
}

torch::Tensor instance_norm_2d(torch::nn::InstanceNorm2d norm, const torch::Tensor& x) {
  const auto& o = norm->options;
  const bool plain = !o.track_running_stats() && (!o.affine() || !(torch::GradMode::is_enabled() &&
                                                                   norm->weight.requires_grad()));
  if (plain && kernel_applies(x)) {
    return channels_last_instance_norm(x, o.affine() ? norm->weight : torch::Tensor(),
                                       o.affine() ? norm->bias : torch::Tensor(), o.eps());
  }
  return norm->forward(x.scalar_type() == torch::kBFloat16 ? x.to(torch::kFloat32) : x);
}

}  // namespace mlg_stereo
