// The libtorch operators the network relies on, checked once per process on the running CPU and library
// against float64 references. libtorch 2.6 (Debian 13) on AVX-512 CPUs computes small transposed 3-D
// convolutions and the input gradients of convolutions (oneDNN's backward-data kernels) wrongly, at times
// non-finite, while its forward convolutions are right; libtorch 1.13 is right on the same CPU. Where an
// operator is wrong the network takes a route around it, says so once on stderr, and `mlg_stereo info` and
// the node's diagnostics show the findings. Training on libtorch 2.x never uses oneDNN's backward kernels.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

namespace mlg_stereo {

// The checked operators, each as the network calls it when its route is "libtorch". A test replaces one with
// a wrong one to see the fallback taken.
struct CheckedOperators {
  using Convolution = std::function<torch::Tensor(const torch::Tensor& x, const torch::Tensor& w,
                                                  const torch::Tensor& bias, int64_t stride, int64_t padding)>;
  Convolution transposed_conv3d;  // conv_transpose3d: BasicConv3d's transposed layers outside the own kernel
  Convolution conv3d;             // conv3d for inference: fast_conv3d's direct oneDNN call
  Convolution trained_conv;       // conv2d/conv3d (by x's rank) with gradients: every convolution in training
  // x: 1 x in x rows x 1 (channels last), w: out x in x 1 x 1: apply_linear's 1x1-convolution route.
  std::function<torch::Tensor(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& bias)> pointwise;
  // softmax(q kᵀ / √d) v of N x heads x L x d: scaled_dot_product's kernels, with and without gradients.
  std::function<torch::Tensor(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v)> attention;
};

// The operators in force (libtorch's and the project's kernels). Replacing an entry is for tests.
CheckedOperators& network_operators();

struct OperatorFinding {
  std::string name;             // e.g. "conv_transpose3d"
  double relative_error = 0;    // max |fp32 - float64| / max |float64| over outputs and gradients (inf: NaN)
  bool right = true;            // relative_error <= kOperatorTolerance
  std::string route;            // what the network runs: "libtorch" or the fallback
  double route_error = 0;       // the same measure for the route taken
};

struct OperatorReport {
  std::vector<OperatorFinding> findings;
  bool all_right() const;
  // "3 of 5 operators right (...); conv_transpose3d wrong (relative error 1.1): own kernel (2.3e-07); ...".
  std::string summary() const;
};

// Right float32 results are within 2e-6 of float64 on the sizes checked; the wrong ones seen are 5-70 % off.
constexpr double kOperatorTolerance = 1e-3;

// Which way the network goes around each operator.
struct OperatorRoutes {
  bool libtorch_transposed_conv3d = true;  // false: the project's kernel (doubling, or zero insertion + conv3d)
  bool direct_onednn_conv3d = true;        // false: torch::conv3d with libtorch's oneDNN off
  bool onednn_in_training = true;          // false: training steps run with libtorch's oneDNN off (always on 2.x)
  bool pointwise_convolution = true;       // false: apply_linear runs nn::Linear
  bool attention_kernels = true;           // false: attention as plain matrix products (attention_in_blocks)
};

// The checks, over the given operators, on the CPU; changes no route. Each wrong operator's finding also
// measures its fallback.
OperatorReport check_operators(const CheckedOperators& ops);
OperatorRoutes routes_for(const OperatorReport& report);

// The report and routes of network_operators(), checked on first use (thread-safe); logged once on stderr
// when an operator is wrong.
OperatorReport operator_report();
OperatorRoutes operator_routes();
// Checks network_operators() again and takes the new routes (tests, after injecting a fault or removing it).
OperatorReport recheck_operators();

// libtorch's own use of oneDNN off while at least one guard lives (process-wide: libtorch's flag is global).
// Off is always right, only slower, so a thread that runs beside a guard stays right.
class WithoutOneDnn {
 public:
  explicit WithoutOneDnn(bool active = true);
  ~WithoutOneDnn();
  WithoutOneDnn(const WithoutOneDnn&) = delete;
  WithoutOneDnn& operator=(const WithoutOneDnn&) = delete;

 private:
  bool active_;
};

// conv_transpose3d(x, weight, stride, padding) from conv3d alone: the input with stride - 1 zeros between
// samples, padded by kernel - 1 - padding, through the flipped, transposed kernel. The route around a wrong
// libtorch transposed convolution; gradients flow. weight: Cin x Cout x k x k x k, padding < kernel.
torch::Tensor transposed_conv3d_by_convolution(const torch::Tensor& x, const torch::Tensor& weight, int64_t stride,
                                               int64_t padding);

}  // namespace mlg_stereo
