#include "mlg_stereo/network/ops/operator_check.hpp"

#include <ATen/Context.h>
#include <ATen/CPUGeneratorImpl.h>
#include <c10/core/impl/LocalDispatchKeySet.h>
#include <torch/version.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <mutex>
#include <sstream>

#include "mlg_stereo/network/ops/attention_ops.hpp"

namespace mlg_stereo {
namespace {

using Tensors = std::vector<torch::Tensor>;
struct Case;
using Function = std::function<torch::Tensor(const Tensors&, const Case&)>;

// Inputs of the given shapes (the first channels-last if asked), with or without gradients; the stride and
// padding of the convolutions.
struct Case {
  std::vector<std::vector<int64_t>> shapes;
  bool gradients;
  int64_t stride = 1, padding = 1;
  bool channels_last = false;
};

// max |a - b| / max |b| (infinite where a is not finite).
double relative_error(const torch::Tensor& a, const torch::Tensor& b) {
  const auto a64 = a.detach().to(torch::kDouble), b64 = b.detach().to(torch::kDouble);
  if (!torch::isfinite(a64).all().item<bool>()) return std::numeric_limits<double>::infinity();
  const double scale = std::max(b64.abs().max().item<double>(), 1e-30);
  return (a64 - b64).abs().max().item<double>() / scale;
}

// The worst relative error of f over g (float64) on these inputs: outputs, and with `gradients` the gradients
// of sum(output * r) for a fixed random r with respect to every input.
double worst_error(const Function& f, const Function& reference, const Tensors& inputs, const Case& c) {
  const bool gradients = c.gradients;
  c10::InferenceMode normal_tensors(false);  // the check may first run inside the node's inference mode
  torch::AutoGradMode grad_mode(gradients);
  Tensors ours, theirs;
  for (const auto& t : inputs) {
    ours.push_back(t.clone().requires_grad_(gradients));
    theirs.push_back(t.to(torch::kDouble).requires_grad_(gradients));
  }
  const auto y = f(ours, c), y_ref = reference(theirs, c);
  if (y.sizes() != y_ref.sizes()) return std::numeric_limits<double>::infinity();
  double worst = relative_error(y, y_ref);
  if (!gradients) return worst;
  auto gen = at::detail::createCPUGenerator(77);
  const auto r = torch::randn(y_ref.sizes(), gen, torch::kDouble);
  const auto g = torch::autograd::grad({(y * r.to(y.scalar_type())).sum()}, ours, {}, false, false, true);
  const auto g_ref = torch::autograd::grad({(y_ref * r).sum()}, theirs);
  for (size_t i = 0; i < g.size(); ++i) {
    worst = std::max(worst, g[i].defined() ? relative_error(g[i], g_ref[i]) : std::numeric_limits<double>::infinity());
  }
  return worst;
}

Tensors random_inputs(const Case& c, uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);  // the global generator (training's) is left alone
  Tensors t;
  for (const auto& s : c.shapes) t.push_back(torch::randn(s, gen, torch::kFloat));
  if (c.channels_last) t[0] = t[0].contiguous(torch::MemoryFormat::ChannelsLast);
  return t;
}

double worst_over(const Function& f, const Function& reference, const std::vector<Case>& cases) {
  double worst = 0;
  uint64_t seed = 1;
  for (const auto& c : cases) worst = std::max(worst, worst_error(f, reference, random_inputs(c, seed++), c));
  return worst;
}

OperatorFinding finding(const std::string& name, double error, const std::string& fallback,
                        const std::function<double()>& fallback_error) {
  OperatorFinding f{name, error, error <= kOperatorTolerance, "libtorch", error};
  if (!f.right) {
    f.route = fallback;
    f.route_error = fallback_error();
  }
  return f;
}

torch::Tensor convolution(const torch::Tensor& x, const torch::Tensor& w, int64_t stride, int64_t padding) {
  return x.dim() == 5 ? torch::conv3d(x, w, {}, stride, padding) : torch::conv2d(x, w, {}, stride, padding);
}

// The sizes where libtorch 2.6's oneDNN was seen wrong on an AMD EPYC with AVX-512, and network-like ones.
const std::vector<Case> kTransposedCases = {{{{1, 4, 2, 3, 4}, {4, 2, 4, 4, 4}}, true, 2},
                                            {{{1, 16, 6, 12, 16}, {16, 8, 4, 4, 4}}, false, 2}};
const std::vector<Case> kConv3dCases = {{{{1, 8, 6, 8, 16}, {8, 8, 3, 3, 3}}, false},
                                        {{{1, 8, 8, 12, 16}, {16, 8, 3, 3, 3}}, false}};
const std::vector<Case> kTrainedCases = {{{{2, 8, 6, 8, 16}, {8, 8, 3, 3, 3}}, true},
                                         {{{2, 8, 8, 12, 16}, {16, 8, 3, 3, 3}}, true, 2},
                                         {{{2, 8, 24, 32}, {8, 8, 3, 3}}, true}};
const std::vector<Case> kPointwiseCases = {{{{1, 24, 4101, 1}, {40, 24, 1, 1}, {40}}, false}};
const std::vector<Case> kAttentionCases = {{{{2, 4, 77, 16}, {2, 4, 77, 16}, {2, 4, 77, 16}}, false},
                                           {{{2, 4, 77, 16}, {2, 4, 77, 16}, {2, 4, 77, 16}}, true},
                                           {{{64, 4, 1, 4}, {64, 4, 9, 4}, {64, 4, 9, 4}}, false}};

torch::Tensor reference_attention(const Tensors& t, const Case&) {
  const auto logits = torch::matmul(t[0], t[1].transpose(-2, -1)) / std::sqrt(static_cast<double>(t[0].size(-1)));
  return torch::matmul(torch::softmax(logits, -1), t[2]);
}

std::atomic<bool> g_checked{false};
std::mutex g_mutex;
OperatorReport g_report;
OperatorRoutes g_routes;

// MLG_STEREO_OPERATOR_CHECK=off: libtorch's operators whatever the check finds (to measure what they do).
bool routes_disabled() {
  const char* v = std::getenv("MLG_STEREO_OPERATOR_CHECK");
  return v != nullptr && std::string(v) == "off";
}

void take(OperatorReport report) {
  if (routes_disabled()) {
    for (auto& f : report.findings) f.route = "libtorch", f.route_error = f.relative_error;
  }
  g_report = report;
  g_routes = routes_disabled() ? OperatorRoutes{} : routes_for(report);
  g_checked = true;
}

void ensure_checked() {
  if (g_checked) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_checked) return;
  take(check_operators(network_operators()));
  if (routes_disabled()) std::cerr << "mlg_stereo: MLG_STEREO_OPERATOR_CHECK=off: libtorch's operators as they are\n";
  if (!g_report.all_right()) std::cerr << "mlg_stereo: libtorch operators on this CPU: " << g_report.summary() << "\n";
}

std::mutex g_onednn_mutex;
int g_onednn_guards = 0;
bool g_onednn_before = true;

}  // namespace

CheckedOperators& network_operators() {
  static CheckedOperators ops{
      [](const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b, int64_t s, int64_t p) {
        return torch::conv_transpose3d(x, w, b, s, p);
      },
      [](const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b, int64_t s, int64_t p) {
        // libtorch 1.13 sends small volumes to its reference loop slow_conv3d (see fast_conv3d): oneDNN directly.
        if (!at::hasMKLDNN() || x.dim() != 5 || torch::GradMode::is_enabled()) return torch::conv3d(x, w, b, s, p);
        return at::mkldnn_convolution(x.contiguous(), w.contiguous(), b, {p, p, p}, {s, s, s}, {1, 1, 1}, 1);
      },
      [](const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b, int64_t s, int64_t p) {
        return x.dim() == 5 ? torch::conv3d(x, w, b, s, p) : torch::conv2d(x, w, b, s, p);
      },
      [](const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) { return torch::conv2d(x, w, b); },
      [](const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) { return attention_kernels(q, k, v); },
  };
  return ops;
}

bool OperatorReport::all_right() const {
  return std::all_of(findings.begin(), findings.end(), [](const OperatorFinding& f) { return f.right; });
}

std::string OperatorReport::summary() const {
  std::ostringstream s;
  s.precision(2);
  const auto right = std::count_if(findings.begin(), findings.end(), [](const OperatorFinding& f) { return f.right; });
  s << right << " of " << findings.size() << " operators right (checked against float64)";
  for (const auto& f : findings) {
    if (!f.right) {
      s << "; " << f.name << " wrong (relative error " << f.relative_error << "): " << f.route << " (" << f.route_error << ")";
    } else if (f.route != "libtorch") {
      s << "; " << f.name << ": " << f.route;
    }
  }
  return s.str();
}

OperatorReport check_operators(const CheckedOperators& ops) {
  // The first forward pass may trigger this check under bf16 autocast: the operators are judged in fp32.
  c10::impl::ExcludeDispatchKeyGuard no_autocast(c10::DispatchKey::AutocastCPU);
  OperatorReport report;
  auto conv_of = [](const CheckedOperators::Convolution& op) {
    return Function([op](const Tensors& t, const Case& c) { return op(t[0], t[1], {}, c.stride, c.padding); });
  };
  // Gradients first: the transposed convolution's fallback trains through them.
  const Function trained_ref = [](const Tensors& t, const Case& c) { return convolution(t[0], t[1], c.stride, c.padding); };
  const double trained = worst_over(conv_of(ops.trained_conv), trained_ref, kTrainedCases);
  report.findings.push_back(finding("convolution gradients", trained, "oneDNN off in training", [&] {
    WithoutOneDnn off;
    return worst_over(trained_ref, trained_ref, kTrainedCases);
  }));
#if TORCH_VERSION_MAJOR >= 2
  // libtorch 2.6's oneDNN backward kernels also go wrong for layouts these cases miss, with heap corruption
  // seen (ONEDNN_MAX_CPU_ISA=AVX2 on an AVX-512 CPU: checks right, training steps NaN, then a double free):
  // training never runs through them (about 5-20 % slower steps, measured).
  if (report.findings.back().right) report.findings.back().route = "oneDNN off in training (libtorch 2.x)";
#endif
  const bool onednn_gradients = report.findings.back().route == "libtorch";

  const Function transposed_ref = [](const Tensors& t, const Case& c) {
    return torch::conv_transpose3d(t[0], t[1], {}, c.stride, c.padding);
  };
  report.findings.push_back(finding("conv_transpose3d", worst_over(conv_of(ops.transposed_conv3d), transposed_ref,
                                                                   kTransposedCases),
                                    "own kernel", [&] {
                                      WithoutOneDnn off(!onednn_gradients);
                                      return worst_over([](const Tensors& t, const Case& c) {
                                        return transposed_conv3d_by_convolution(t[0], t[1], c.stride, c.padding);
                                      }, transposed_ref, kTransposedCases);
                                    }));

  const Function conv3d_ref = [](const Tensors& t, const Case& c) { return torch::conv3d(t[0], t[1], {}, c.stride, c.padding); };
  report.findings.push_back(finding("conv3d", worst_over(conv_of(ops.conv3d), conv3d_ref, kConv3dCases),
                                    "torch::conv3d with oneDNN off", [&] {
                                      WithoutOneDnn off;
                                      return worst_over(conv3d_ref, conv3d_ref, kConv3dCases);
                                    }));

  const Function pointwise_ref = [](const Tensors& t, const Case&) {  // the rows' linear map, as a matrix product
    const auto rows = t[0].squeeze(3).squeeze(0).t();      // rows x in
    return torch::addmm(t[2], rows, t[1].flatten(1).t()).t().unsqueeze(0).unsqueeze(3);
  };
  report.findings.push_back(finding("1x1 convolution of linear layers", worst_over([&](const Tensors& t, const Case&) {
                                      return ops.pointwise(t[0].contiguous(torch::MemoryFormat::ChannelsLast), t[1], t[2]);
                                    }, pointwise_ref, kPointwiseCases),
                                    "nn::Linear", [&] { return worst_over(pointwise_ref, pointwise_ref, kPointwiseCases); }));

  report.findings.push_back(finding("attention", worst_over([&](const Tensors& t, const Case&) { return ops.attention(t[0], t[1], t[2]); },
                                                            reference_attention, kAttentionCases),
                                    "plain matrix products", [&] {
                                      return worst_over([](const Tensors& t, const Case&) { return attention_in_blocks(t[0], t[1], t[2]); },
                                                        reference_attention, kAttentionCases);
                                    }));
  return report;
}

OperatorRoutes routes_for(const OperatorReport& report) {
  OperatorRoutes r;
  for (const auto& f : report.findings) {
    if (f.route == "libtorch") continue;
    if (f.name == "convolution gradients") r.onednn_in_training = false;
    if (f.name == "conv_transpose3d") r.libtorch_transposed_conv3d = false;
    if (f.name == "conv3d") r.direct_onednn_conv3d = false;
    if (f.name == "1x1 convolution of linear layers") r.pointwise_convolution = false;
    if (f.name == "attention") r.attention_kernels = false;
  }
  return r;
}

OperatorReport operator_report() {
  ensure_checked();
  std::lock_guard<std::mutex> lock(g_mutex);
  return g_report;
}

OperatorRoutes operator_routes() {
  ensure_checked();
  std::lock_guard<std::mutex> lock(g_mutex);
  return g_routes;
}

OperatorReport recheck_operators() {
  std::lock_guard<std::mutex> lock(g_mutex);
  take(check_operators(network_operators()));
  return g_report;
}

WithoutOneDnn::WithoutOneDnn(bool active) : active_(active) {
  if (!active_) return;
  std::lock_guard<std::mutex> lock(g_onednn_mutex);
  if (g_onednn_guards++ == 0) {
    g_onednn_before = at::globalContext().userEnabledMkldnn();
    at::globalContext().setUserEnabledMkldnn(false);
  }
}

WithoutOneDnn::~WithoutOneDnn() {
  if (!active_) return;
  std::lock_guard<std::mutex> lock(g_onednn_mutex);
  if (--g_onednn_guards == 0) at::globalContext().setUserEnabledMkldnn(g_onednn_before);
}

torch::Tensor transposed_conv3d_by_convolution(const torch::Tensor& x, const torch::Tensor& weight, int64_t stride,
                                               int64_t padding) {
  TORCH_CHECK(x.dim() == 5 && weight.dim() == 5 && weight.size(0) == x.size(1) && weight.size(2) == weight.size(3) &&
                  weight.size(3) == weight.size(4) && stride >= 1 && padding >= 0 && padding < weight.size(2),
              "transposed_conv3d_by_convolution: expects N x Cin x D x H x W, a cubic Cin x Cout x k x k x k kernel, "
              "stride >= 1 and 0 <= padding < k; got ", x.sizes(), ", ", weight.sizes(), ", stride ", stride,
              ", padding ", padding);
  const int64_t k = weight.size(2), edge = k - 1 - padding;
  std::vector<int64_t> spread{x.size(0), x.size(1)};
  for (int64_t i = 2; i < 5; ++i) spread.push_back((x.size(i) - 1) * stride + 1);
  auto zeros = torch::zeros(spread, x.options());  // N x Cin x ((D - 1) s + 1) x ...: x at every s-th sample
  auto samples = zeros;
  for (int64_t i = 2; i < 5; ++i) samples = samples.slice(i, 0, c10::nullopt, stride);
  samples.copy_(x);
  const auto padded = torch::nn::functional::pad(zeros, torch::nn::functional::PadFuncOptions(std::vector<int64_t>(6, edge)));
  const std::vector<int64_t> unit{1, 1, 1}, none{0, 0, 0};
  return torch::conv3d(padded, weight.transpose(0, 1).flip({2, 3, 4}), {}, unit, none);  // N x Cout x ((D-1) s - 2p + k) ...
}

}  // namespace mlg_stereo
