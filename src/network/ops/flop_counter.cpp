#include "mlg_stereo/network/ops/flop_counter.hpp"

#include <atomic>
#include <cstring>
#include <stdexcept>

#include <ATen/record_function.h>
#include <torch/torch.h>

namespace mlg_stereo {
namespace {

std::atomic<bool> g_counting{false};
std::atomic<uint64_t> g_flops{0};
thread_local int t_depth = 0;  // counted operators open on this thread: inner calls of one are not counted again

enum class Kind { None, Convolution, TransposedConvolution, MaybeTransposed, Mm, Bmm, AddMm, BaddBmm };

Kind kind_of(const char* name) {
  static const std::pair<const char*, Kind> kinds[] = {
      {"aten::conv1d", Kind::Convolution},           {"aten::conv2d", Kind::Convolution},
      {"aten::conv3d", Kind::Convolution},           {"aten::mkldnn_convolution", Kind::Convolution},
      {"aten::conv_transpose1d", Kind::TransposedConvolution},
      {"aten::conv_transpose2d", Kind::TransposedConvolution},
      {"aten::conv_transpose3d", Kind::TransposedConvolution},
      {"aten::convolution", Kind::MaybeTransposed},  {"aten::_convolution", Kind::MaybeTransposed},
      {"aten::mm", Kind::Mm},                        {"aten::bmm", Kind::Bmm},
      {"aten::addmm", Kind::AddMm},                  {"aten::baddbmm", Kind::BaddBmm}};
  for (const auto& [n, k] : kinds) {
    if (std::strcmp(name, n) == 0) return k;
  }
  return Kind::None;
}

const at::Tensor* tensor_in(c10::ArrayRef<const c10::IValue> values, size_t i) {
  return i < values.size() && values[i].isTensor() ? &values[i].toTensor() : nullptr;
}

// What the enter callback reads from the inputs (valid only there) for the exit callback, which knows the output.
struct Pending : at::ObserverContext {
  double flops = 0;           // a matrix product's, complete
  double per_output = 0;      // a convolution's multiply-adds per output element x 2, 0 for a product
};

// A convolution: each output element takes Cin/groups x kernel multiply-adds; a transposed one spreads each input
// element over Cout/groups x kernel outputs. The weight's first dimension is Cout (Cin when transposed).
void read_convolution(c10::ArrayRef<const c10::IValue> in, Kind kind, Pending& p) {
  const at::Tensor *input = tensor_in(in, 0), *weight = tensor_in(in, 1);
  if (input == nullptr || weight == nullptr || weight->dim() < 3 || weight->size(0) == 0) return;
  bool transposed = kind == Kind::TransposedConvolution;
  if (kind == Kind::MaybeTransposed) transposed = in.size() > 6 && in[6].isBool() && in[6].toBool();
  const double per_weight_row = static_cast<double>(weight->numel()) / static_cast<double>(weight->size(0));
  if (transposed) {
    p.flops = 2.0 * per_weight_row * static_cast<double>(input->numel());
  } else {
    p.per_output = 2.0 * per_weight_row;
  }
}

// Matrix products: 2 M N K per matrix; the first factor is input 0 (mm, bmm) or 1 (addmm, baddbmm).
void read_product(c10::ArrayRef<const c10::IValue> in, Kind kind, Pending& p) {
  const size_t first = (kind == Kind::AddMm || kind == Kind::BaddBmm) ? 1 : 0;
  const at::Tensor *a = tensor_in(in, first), *b = tensor_in(in, first + 1);
  if (a == nullptr || b == nullptr || a->dim() < 2 || b->dim() < 2) return;
  const double batch = a->dim() == 3 ? static_cast<double>(a->size(0)) : 1.0;
  p.flops = 2.0 * batch * static_cast<double>(a->size(-2)) * static_cast<double>(a->size(-1)) *
            static_cast<double>(b->size(-1));
}

std::unique_ptr<at::ObserverContext> on_enter(const at::RecordFunction& fn) {
  const Kind kind = kind_of(fn.name());
  if (kind == Kind::None || t_depth++ > 0) return nullptr;  // not counted, or inside a counted one
  auto pending = std::make_unique<Pending>();
  const bool product = kind == Kind::Mm || kind == Kind::Bmm || kind == Kind::AddMm || kind == Kind::BaddBmm;
  if (product) {
    read_product(fn.inputs(), kind, *pending);
  } else {
    read_convolution(fn.inputs(), kind, *pending);
  }
  return pending;
}

void on_exit(const at::RecordFunction& fn, at::ObserverContext* context) {
  if (kind_of(fn.name()) == Kind::None) return;
  --t_depth;
  const auto* pending = static_cast<const Pending*>(context);
  if (pending == nullptr) return;
  double flops = pending->flops;
  if (pending->per_output > 0 && !fn.outputs().empty() && fn.outputs()[0].isTensor()) {
    flops = pending->per_output * static_cast<double>(fn.outputs()[0].toTensor().numel());
  }
  add_flops(flops);
}

}  // namespace

FlopCount::FlopCount() {
  if (g_counting.exchange(true)) throw std::logic_error("FlopCount: one is already counting");
  g_flops = 0;
  handle_ = at::addGlobalCallback(
      at::RecordFunctionCallback(on_enter, on_exit).needsInputs(true).needsOutputs(true).scopes(
          {at::RecordScope::FUNCTION}));
}

FlopCount::~FlopCount() {
  at::removeCallback(handle_);
  g_counting = false;
}

double FlopCount::flops() const { return static_cast<double>(g_flops.load()); }

bool counting_flops() { return g_counting.load(std::memory_order_relaxed); }

void add_flops(double flops) {
  if (counting_flops() && flops > 0) g_flops += static_cast<uint64_t>(flops);
}

double flops_counted() { return counting_flops() ? static_cast<double>(g_flops.load()) : 0.0; }

}  // namespace mlg_stereo
