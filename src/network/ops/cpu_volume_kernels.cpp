#include "mlg_stereo/network/ops/cpu_volume_kernels.hpp"

#include <ATen/Parallel.h>

#include <algorithm>

#include "mlg_stereo/network/ops/cpu_features.hpp"
#include "mlg_stereo/network/ops/flop_counter.hpp"

#if MLG_AVX2_KERNELS
#include <immintrin.h>
#endif

namespace mlg_stereo {
namespace {

#if MLG_AVX2_KERNELS

// One row y of one group: out[z * z_stride + x] = inv * sum_c l[c][x] r[c][x - z] for x >= z, else 0.
// l, r: the group's first channel at row y, channels channel_stride apart, W contiguous floats each.
MLG_AVX2 void group_row(const float* l, const float* r, int64_t channels, int64_t channel_stride, int64_t w,
                        float inv, float* out, int64_t z_stride) {
  const __m256 scale = _mm256_set1_ps(inv);
  for (int64_t z = 0; z < w; ++z) {
    float* o = out + z * z_stride;
    std::fill(o, o + z, 0.0f);
    const float* lz = l + z;
    const int64_t n = w - z;
    int64_t x = 0;
    for (; x + 8 <= n; x += 8) {
      __m256 s = _mm256_mul_ps(_mm256_loadu_ps(lz + x), _mm256_loadu_ps(r + x));
      for (int64_t c = 1; c < channels; ++c)
        s = _mm256_fmadd_ps(_mm256_loadu_ps(lz + c * channel_stride + x), _mm256_loadu_ps(r + c * channel_stride + x), s);
      _mm256_storeu_ps(o + z + x, _mm256_mul_ps(s, scale));
    }
    for (; x < n; ++x) {
      float s = 0.0f;
      for (int64_t c = 0; c < channels; ++c) s += lz[c * channel_stride + x] * r[c * channel_stride + x];
      o[z + x] = s * inv;
    }
  }
}

// A C x D x H x W volume and its 3x3x3 one-channel kernel (C x 27).
struct Volume {
  const float* data;
  int64_t channels, depth, height, width;
  const float* row(int64_t c, int64_t d, int64_t y) const { return data + ((c * depth + d) * height + y) * width; }
};

// Output columns x .. x + 8V - 1 of row (d, y); reads columns x - 1 .. x + 8V, so 1 <= x <= W - 1 - 8V.
template <int V>
MLG_AVX2 void conv_chunk(const Volume& in, const float* kernel, int64_t d, int64_t y, int64_t x, float* out) {
  __m256 acc[V];
  for (int v = 0; v < V; ++v) acc[v] = _mm256_setzero_ps();
  for (int64_t c = 0; c < in.channels; ++c)
    for (int64_t dz = -1; dz <= 1; ++dz) {
      if (d + dz < 0 || d + dz >= in.depth) continue;
      for (int64_t dy = -1; dy <= 1; ++dy) {
        if (y + dy < 0 || y + dy >= in.height) continue;
        const float* row = in.row(c, d + dz, y + dy) + x - 1;
        const float* k = kernel + c * 27 + (dz + 1) * 9 + (dy + 1) * 3;
        for (int dx = 0; dx < 3; ++dx) {
          const __m256 kv = _mm256_set1_ps(k[dx]);
          for (int v = 0; v < V; ++v) acc[v] = _mm256_fmadd_ps(kv, _mm256_loadu_ps(row + dx + 8 * v), acc[v]);
        }
      }
    }
  for (int v = 0; v < V; ++v) _mm256_storeu_ps(out + x + 8 * v, acc[v]);
}

// Output column x of row (d, y) with every bound checked (the edges, and volumes too narrow for chunks).
float conv_at(const Volume& in, const float* kernel, int64_t d, int64_t y, int64_t x) {
  float s = 0.0f;
  for (int64_t c = 0; c < in.channels; ++c)
    for (int64_t dz = -1; dz <= 1; ++dz)
      for (int64_t dy = -1; dy <= 1; ++dy)
        for (int64_t dx = -1; dx <= 1; ++dx) {
          const int64_t zz = d + dz, yy = y + dy, xx = x + dx;
          if (zz < 0 || zz >= in.depth || yy < 0 || yy >= in.height || xx < 0 || xx >= in.width) continue;
          s += kernel[c * 27 + (dz + 1) * 9 + (dy + 1) * 3 + dx + 1] * in.row(c, zz, yy)[xx];
        }
  return s;
}

// Chunks of 8V columns over 1 .. W - 2; the last one is moved left to end at W - 2 (it recomputes a few
// columns, with the same values), so it needs W >= 8V + 2.
template <int V>
MLG_AVX2 void conv_row_chunks(const Volume& in, const float* kernel, int64_t d, int64_t y, float* out) {
  const int64_t last = in.width - 1 - 8 * V;
  for (int64_t x = 1; x < in.width - 1; x += 8 * V) conv_chunk<V>(in, kernel, d, y, std::min(x, last), out);
}

void conv_row(const Volume& in, const float* kernel, int64_t d, int64_t y, float* out) {
  const int64_t w = in.width;
  if (w >= 34) {
    conv_row_chunks<4>(in, kernel, d, y, out);
  } else if (w >= 10) {
    conv_row_chunks<1>(in, kernel, d, y, out);
  } else {
    for (int64_t x = 1; x < w - 1; ++x) out[x] = conv_at(in, kernel, d, y, x);
  }
  out[0] = conv_at(in, kernel, d, y, 0);
  if (w > 1) out[w - 1] = conv_at(in, kernel, d, y, w - 1);
}

#endif  // MLG_AVX2_KERNELS

}  // namespace

bool cpu_volume_kernels_apply(const std::vector<torch::Tensor>& tensors) {
  return cpu_float_inference(tensors) && cpu_has_avx2_fma();
}

CorrelationVolumes direct_correlation_volumes(const torch::Tensor& left, const torch::Tensor& right, int64_t groups) {
  TORCH_CHECK(cpu_volume_kernels_apply({left, right}), "direct_correlation_volumes: needs float32 CPU tensors "
              "without gradients and an AVX2 CPU");
  TORCH_CHECK(left.dim() == 4 && left.sizes() == right.sizes() && groups > 0 && left.size(1) % groups == 0,
              "direct_correlation_volumes: left ", left.sizes(), " and right ", right.sizes(),
              " must be equal B x C x H x W with C divisible by ", groups, " groups");
  const auto l = left.contiguous(), r = right.contiguous();
  const auto b = l.size(0), c = l.size(1), h = l.size(2), w = l.size(3), cg = c / groups;
  CorrelationVolumes out;
  out.group_all_pairs = torch::empty({b, groups, w, h, w}, l.options());
  add_flops(2.0 * static_cast<double>(b * c * h) * static_cast<double>(w * w));  // each group's mean of products
#if MLG_AVX2_KERNELS
  const float *lp = l.data_ptr<float>(), *rp = r.data_ptr<float>();
  float* gp = out.group_all_pairs.data_ptr<float>();
  const float inv = 1.0f / static_cast<float>(cg);
  at::parallel_for(0, b * groups * h, 8, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {  // i = (n, g, y)
      const int64_t y = i % h, g = (i / h) % groups, n = i / (h * groups);
      const int64_t in_offset = ((n * c + g * cg) * h + y) * w;
      group_row(lp + in_offset, rp + in_offset, cg, h * w, w, inv, gp + ((n * groups + g) * w * h + y) * w, h * w);
    }
  });
#endif
  // APC: one matmul per row with all C channels as the inner size (B H x W x C by B H x C x W).
  const auto lt = l.permute({0, 2, 3, 1}).reshape({b * h, w, c});
  const auto rt = r.permute({0, 2, 1, 3}).reshape({b * h, c, w});
  out.all_pairs = torch::bmm(lt, rt).view({b, h, w, w});
  return out;
}

torch::Tensor one_channel_conv3d(const torch::Tensor& x, const torch::Tensor& weight) {
  TORCH_CHECK(x.dim() == 5 && weight.dim() == 5 && weight.size(0) == 1 && weight.size(1) == x.size(1) &&
                  weight.size(2) == 3 && weight.size(3) == 3 && weight.size(4) == 3,
              "one_channel_conv3d: expects N x C x D x H x W and a 1 x C x 3 x 3 x 3 kernel; got ", x.sizes(), " and ",
              weight.sizes());
  if (!cpu_volume_kernels_apply({x, weight})) return torch::conv3d(x, weight, {}, 1, 1);
  const auto in = x.contiguous();
  const auto kernel = weight.reshape({x.size(1), 27}).contiguous();
  const auto n = in.size(0), c = in.size(1), d = in.size(2), h = in.size(3), w = in.size(4);
  auto out = torch::empty({n, 1, d, h, w}, in.options());
  add_flops(2.0 * 27.0 * static_cast<double>(c) * static_cast<double>(n * d * h * w));
#if MLG_AVX2_KERNELS
  const float* kp = kernel.data_ptr<float>();
  float* op = out.data_ptr<float>();
  at::parallel_for(0, n * d * h, 16, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {  // i = (item, d, y)
      const int64_t y = i % h, z = (i / h) % d, item = i / (d * h);
      const Volume volume{in.data_ptr<float>() + item * c * d * h * w, c, d, h, w};
      conv_row(volume, kp, z, y, op + ((item * d + z) * h + y) * w);
    }
  });
#endif
  return out;
}

}  // namespace mlg_stereo
