#include "mlg_stereo/network/ops/patch_embedding_kernel.hpp"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <variant>
#include <vector>

#include "mlg_stereo/network/gapc_patch_embedding.hpp"
#include "mlg_stereo/network/ops/cpu_features.hpp"
#include "mlg_stereo/network/positional_encoding.hpp"

// The 64-byte vectors below never cross an interface (internal functions, inlined into the clones): the ABI
// note GCC gives for them in the clones without AVX-512 (-Wpsabi, also at the end of the file, for the clones'
// dispatch) does not apply. Off for this file.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace mlg_stereo {
namespace {

constexpr int kLanes = 16;  // pixels a group: one AVX-512 register of floats per value

// One strided convolution (k6 s2 p2): weight Co x Ci x 6, bias Co.
struct Layer {
  const float* weight;
  const float* bias;
  int64_t in, out;
};

// Everything a group reads: the layers, the tokens' encoding and the FFN and norm parameters.
struct Embedding {
  std::vector<Layer> proj;
  int64_t groups = 0, length = 0, tokens = 0, embed = 0, token_dim = 0;  // length: Z padded to the stride
  std::vector<float> encoding;                                           // embed x tokens
  const float *w1 = nullptr, *b1 = nullptr, *w2 = nullptr, *b2 = nullptr, *gamma = nullptr, *beta = nullptr;
  float eps = 1e-5f;
};

#if defined(__x86_64__) && defined(__GNUC__)
#define MLG_LANE_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define MLG_LANE_CLONES
#endif

// 16 lanes as one GCC/Clang vector: one AVX-512 register, two AVX2 or four SSE ones in the clones below.
// Read and written through unaligned pointers (the buffers are plain float arrays).
typedef float Lanes __attribute__((vector_size(kLanes * sizeof(float))));
typedef float UnalignedLanes __attribute__((vector_size(kLanes * sizeof(float)), aligned(4)));

inline Lanes load(const float* p) { return *reinterpret_cast<const UnalignedLanes*>(p); }
inline void store(float* p, Lanes v) { *reinterpret_cast<UnalignedLanes*>(p) = v; }
inline Lanes splat(float v) { return Lanes{} + v; }
inline Lanes relu(Lanes v) { return v > 0 ? v : 0; }

// Where a layer reads its input: value (channel i, position z) of lane l at base[i * channel + z * position + l];
// positions from `valid` on are zeros (the padding to the stride), as are those below 0.
struct Input {
  const float* base;
  int64_t channel, position, valid;
};

// Outputs computed together: independent accumulators, so that the multiply-adds do not wait on each other's
// latency (one accumulator ran at a quarter of the throughput).
constexpr int64_t kOutputs = 8;

// out[o][t][lane] = bias[o] + sum over i, k of weight[o][i][k] in(i, 2t + k - 2)[lane], ReLU'd unless last:
// one strided convolution over `length` positions for 16 pixels at once, out as Co x length/2 x 16.
MLG_LANE_CLONES
void strided_conv(const Layer& layer, const Input& in, int64_t length, bool apply_relu, float* out) {
  const int64_t out_length = length / 2;
  for (int64_t t = 0; t < out_length; ++t) {
    const int64_t k0 = std::max<int64_t>(0, 2 - 2 * t), k1 = std::min<int64_t>(6, in.valid + 2 - 2 * t);
    for (int64_t o0 = 0; o0 < layer.out; o0 += kOutputs) {
      const int64_t count = std::min(kOutputs, layer.out - o0);
      Lanes acc[kOutputs];
      for (int64_t j = 0; j < count; ++j) acc[j] = splat(layer.bias[o0 + j]);
      for (int64_t i = 0; i < layer.in; ++i) {
        const float* x = in.base + i * in.channel + (2 * t - 2) * in.position;
        for (int64_t k = k0; k < k1; ++k) {
          const Lanes value = load(x + k * in.position);
          const float* w = layer.weight + (o0 * layer.in + i) * 6 + k;  // weight[o0 + j][i][k] at w[j * in * 6]
          for (int64_t j = 0; j < count; ++j) acc[j] += w[j * layer.in * 6] * value;
        }
      }
      for (int64_t j = 0; j < count; ++j) {
        store(out + ((o0 + j) * out_length + t) * kLanes, apply_relu ? relu(acc[j]) : acc[j]);
      }
    }
  }
}

// y = bias + weight x (d x d weight, d values of 16 lanes), ReLU'd where asked, kOutputs rows at a time.
MLG_LANE_CLONES
void dense(const float* weight, const float* bias, const float* x, int64_t d, bool apply_relu, float* y) {
  for (int64_t j0 = 0; j0 < d; j0 += kOutputs) {
    const int64_t count = std::min(kOutputs, d - j0);
    Lanes acc[kOutputs];
    for (int64_t j = 0; j < count; ++j) acc[j] = splat(bias[j0 + j]);
    for (int64_t c = 0; c < d; ++c) {
      const Lanes value = load(x + c * kLanes);
      for (int64_t j = 0; j < count; ++j) acc[j] += weight[(j0 + j) * d + c] * value;
    }
    for (int64_t j = 0; j < count; ++j) store(y + (j0 + j) * kLanes, apply_relu ? relu(acc[j]) : acc[j]);
  }
}

// One token for 16 pixels: its Ce features and encoding -> FFN_coord -> LayerNorm, written to `out` (token_dim x
// 16). v, h: scratch of token_dim x 16.
MLG_LANE_CLONES
void token(const Embedding& e, const float* x, int64_t t, float* v, float* h, float* out) {
  const int64_t d = e.token_dim;
  for (int64_t c = 0; c < e.embed; ++c) {
    store(v + c * kLanes, load(x + (c * e.tokens + t) * kLanes));
    store(v + (e.embed + c) * kLanes, splat(e.encoding[c * e.tokens + t]));
  }
  dense(e.w1, e.b1, v, d, true, h);     // 1x1, ReLU
  dense(e.w2, e.b2, h, d, false, out);  // 1x1
  Lanes mean = splat(0.0f);
  for (int64_t j = 0; j < d; ++j) mean += load(out + j * kLanes);
  mean /= static_cast<float>(d);
  Lanes var = splat(0.0f);
  for (int64_t j = 0; j < d; ++j) {
    const Lanes centred = load(out + j * kLanes) - mean;
    var += centred * centred;
  }
  var = var / static_cast<float>(d) + e.eps;
  Lanes inverse;
  for (int l = 0; l < kLanes; ++l) inverse[l] = 1.0f / std::sqrt(var[l]);
  for (int64_t j = 0; j < d; ++j) {
    store(out + j * kLanes, (load(out + j * kLanes) - mean) * inverse * e.gamma[j] + e.beta[j]);
  }
}

Embedding describe(const GapcPatchEmbeddingImpl& m, int64_t z) {
  Embedding e;
  e.length = z + (m.patch_stride - z % m.patch_stride) % m.patch_stride;
  e.tokens = e.length / m.patch_stride;
  e.embed = m.embed_dim;
  e.token_dim = 2 * m.embed_dim;
  for (const auto& child : m.proj->children()) {
    if (const auto* conv = child->as<torch::nn::Conv1dImpl>()) {
      e.proj.push_back({conv->weight.data_ptr<float>(), conv->bias.data_ptr<float>(), conv->weight.size(1),
                        conv->weight.size(0)});
    }
  }
  e.groups = e.proj.front().in;
  const auto centre = torch::arange(e.tokens, torch::kFloat32) * static_cast<double>(m.patch_stride) + m.patch_stride / 2.0;
  const auto pe = sine_encoding_1d(centre, m.embed_dim).t().contiguous();  // Ce x T, as forward_columns builds it
  e.encoding.assign(pe.data_ptr<float>(), pe.data_ptr<float>() + pe.numel());
  const auto* fc1 = m.ffn_coord->children()[0]->as<torch::nn::Conv1dImpl>();
  const auto* fc2 = m.ffn_coord->children()[2]->as<torch::nn::Conv1dImpl>();
  e.w1 = fc1->weight.data_ptr<float>();
  e.b1 = fc1->bias.data_ptr<float>();
  e.w2 = fc2->weight.data_ptr<float>();
  e.b2 = fc2->bias.data_ptr<float>();
  e.gamma = m.norm->weight.data_ptr<float>();
  e.beta = m.norm->bias.data_ptr<float>();
  e.eps = static_cast<float>(m.norm->options.eps());
  return e;
}

}  // namespace

bool patch_embedding_kernel_applies(const GapcPatchEmbeddingImpl& m, const torch::Tensor& columns) {
  if (columns.dim() != 3 || columns.stride(2) != 1 || columns.size(2) < 1) return false;
  std::vector<torch::Tensor> tensors{columns, m.norm->weight, m.norm->bias};
  int64_t convs = 0;
  for (const auto& child : m.proj->children()) {
    if (const auto* conv = child->as<torch::nn::Conv1dImpl>()) {
      const auto& o = conv->options;
      // padding_t is c10::variant in libtorch 1.x and std::variant in 2.x (see doubling_transposed_conv.cpp).
      using std::get_if;
      const auto* padding = get_if<torch::ExpandingArray<1>>(&o.padding());
      if ((*o.kernel_size())[0] != 6 || (*o.stride())[0] != 2 || padding == nullptr || (**padding)[0] != 2 ||
          (*o.dilation())[0] != 1 || o.groups() != 1 || !conv->bias.defined()) {
        return false;
      }
      tensors.insert(tensors.end(), {conv->weight, conv->bias});
      ++convs;
    } else if (child->as<torch::nn::ReLUImpl>() == nullptr) {
      return false;
    }
  }
  if (convs == 0 || m.ffn_coord->size() != 3) return false;
  for (const size_t i : {size_t{0}, size_t{2}}) {
    const auto* conv = m.ffn_coord->children()[i]->as<torch::nn::Conv1dImpl>();
    if (conv == nullptr || !conv->bias.defined()) return false;
    tensors.insert(tensors.end(), {conv->weight, conv->bias});
  }
  if (!m.norm->options.elementwise_affine()) return false;
  // The parameters are read as raw arrays; the columns through their strides.
  const bool contiguous = std::all_of(tensors.begin() + 1, tensors.end(), [](const auto& t) { return t.is_contiguous(); });
  return contiguous && cpu_float_inference(tensors);
}

torch::Tensor fused_patch_embedding(const GapcPatchEmbeddingImpl& m, const torch::Tensor& columns) {
  TORCH_CHECK(patch_embedding_kernel_applies(m, columns), "fused_patch_embedding: needs float32 CPU columns G x Z x ",
              "N with the pixels' stride 1, no gradient, and the module's layers as built; got ", columns.sizes());
  const int64_t g = columns.size(0), z = columns.size(1), n = columns.size(2);
  const Embedding e = describe(m, z);
  TORCH_CHECK(g == e.groups, "fused_patch_embedding: ", g, " groups for a first layer of ", e.groups);
  int64_t widest = e.groups * e.length;  // the largest layer's values per lane
  for (size_t i = 0, length = e.length; i < e.proj.size(); ++i, length /= 2) {
    widest = std::max<int64_t>(widest, e.proj[i].out * static_cast<int64_t>(length / 2));
  }
  auto out = torch::empty({n, e.tokens, e.token_dim}, columns.options());
  const float* in = columns.data_ptr<float>();
  float* o = out.data_ptr<float>();
  const int64_t sg = columns.stride(0), sz = columns.stride(1);
  // Blocks of 8 groups: a block's GAPC rows are copied into a buffer first (G x Z rows of 128 contiguous
  // pixels: streaming reads), because a group read in place touches G x Z cache lines megabytes apart.
  constexpr int64_t kBlock = 8 * kLanes;
  const int64_t blocks = (n + kBlock - 1) / kBlock;
  at::parallel_for(0, blocks, 1, [&](int64_t begin, int64_t end) {
    std::vector<float> rows(static_cast<size_t>(g * z * kBlock));
    std::vector<float> a(static_cast<size_t>(widest * kLanes)), b(a.size());
    std::vector<float> v(static_cast<size_t>(e.token_dim * kLanes)), h(v.size()), y(v.size());
    for (int64_t block = begin; block < end; ++block) {
      const int64_t q0 = block * kBlock, width = std::min<int64_t>(kBlock, n - q0);
      if (width < kBlock) std::fill(rows.begin(), rows.end(), 0.0f);  // the missing lanes: 0
      for (int64_t i = 0; i < g; ++i) {
        for (int64_t k = 0; k < z; ++k) std::copy_n(in + i * sg + k * sz + q0, width, &rows[(i * z + k) * kBlock]);
      }
      for (int64_t p0 = q0; p0 < q0 + width; p0 += kLanes) {
        const int64_t lanes = std::min<int64_t>(kLanes, n - p0);
        Input input{&rows[p0 - q0], z * kBlock, kBlock, z};
        int64_t length = e.length;
        for (size_t i = 0; i < e.proj.size(); ++i, length /= 2) {
          strided_conv(e.proj[i], input, length, i + 1 < e.proj.size(), a.data());
          std::swap(a, b);  // b: this layer's output, the next one's input
          input = Input{b.data(), (length / 2) * kLanes, kLanes, length / 2};
        }
        for (int64_t t = 0; t < e.tokens; ++t) {  // b: Ce x T x lanes
          token(e, b.data(), t, v.data(), h.data(), y.data());
          for (int64_t l = 0; l < lanes; ++l) {
            float* row = o + ((p0 + l) * e.tokens + t) * e.token_dim;
            for (int64_t j = 0; j < e.token_dim; ++j) row[j] = y[j * kLanes + l];
          }
        }
      }
    }
  });
  return out;
}

}  // namespace mlg_stereo
