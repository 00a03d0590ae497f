#include "mlg_stereo/weights/state_dict.hpp"

#include <vector>

#include "detail.hpp"

namespace mlg_stereo {
namespace {

constexpr size_t kMaxListed = 20;

std::string with_dot(const std::string& prefix) {
  return prefix.empty() || prefix.back() == '.' ? prefix : prefix + ".";
}

bool starts_with(const std::string& s, const std::string& prefix) { return s.compare(0, prefix.size(), prefix) == 0; }

std::string listing(const std::string& title, const std::vector<std::string>& items) {
  std::string s = "\n  " + std::to_string(items.size()) + " " + title + ":";
  for (size_t i = 0; i < items.size() && i < kMaxListed; ++i) s += "\n    " + items[i];
  if (items.size() > kMaxListed) s += "\n    ... and " + std::to_string(items.size() - kMaxListed) + " more";
  return s;
}

// target: module tensors under their names relative to the prefix.
void check_and_copy(const TensorMap& target, const TensorMap& tensors, const std::string& what) {
  std::vector<std::string> missing, unexpected, mismatched;
  for (const auto& [key, dst] : target) {
    auto it = tensors.find(key);
    if (it == tensors.end()) missing.push_back(key);
    else if (!it->second.defined() || it->second.sizes() != dst.sizes())
      mismatched.push_back(key + ": expected " + detail::shape_string(dst.sizes()) + ", found " +
                           (it->second.defined() ? detail::shape_string(it->second.sizes()) : std::string("undefined")));
  }
  for (const auto& kv : tensors)
    if (!target.count(kv.first)) unexpected.push_back(kv.first);
  if (!missing.empty() || !unexpected.empty() || !mismatched.empty()) {
    std::string msg = what + ": weights do not match the module";
    if (!missing.empty()) msg += listing("missing keys", missing);
    if (!unexpected.empty()) msg += listing("unexpected keys", unexpected);
    if (!mismatched.empty()) msg += listing("shape mismatches", mismatched);
    throw std::runtime_error(msg);
  }
  torch::NoGradGuard no_grad;
  for (const auto& [key, dst] : target) {
    torch::Tensor d = dst;  // shares the module's storage
    d.copy_(tensors.at(key));
  }
}

}  // namespace

TensorMap state_dict(const torch::nn::Module& m) {
  TensorMap out;
  for (const auto& p : m.named_parameters(/*recurse=*/true)) out[p.key()] = p.value();
  for (const auto& b : m.named_buffers(/*recurse=*/true)) out[b.key()] = b.value();
  return out;
}

void load_state_dict_strict(torch::nn::Module& m, const TensorMap& tensors, const std::string& source) {
  check_and_copy(state_dict(m), tensors, source);
}

TensorMap select_prefix(const TensorMap& tensors, const std::string& prefix) {
  const std::string p = with_dot(prefix);
  TensorMap out;
  for (const auto& [key, t] : tensors)
    if (starts_with(key, p)) out[key.substr(p.size())] = t;
  return out;
}

void load_state_dict_partial(torch::nn::Module& m, const TensorMap& tensors, const std::string& prefix,
                             const std::string& source) {
  const TensorMap target = select_prefix(state_dict(m), prefix);
  if (target.empty())
    throw std::runtime_error(source + ": the module has no parameters or buffers under \"" + with_dot(prefix) + "\"");
  check_and_copy(target, tensors, source + " (into \"" + with_dot(prefix) + "\")");
}

}  // namespace mlg_stereo
