#include "mlg_stereo/network/constant_cache.hpp"

#include <sstream>

namespace mlg_stereo {

torch::Tensor ConstantCache::get(const std::vector<int64_t>& sizes, const torch::TensorOptions& options,
                                 const std::function<torch::Tensor()>& make) {
  std::ostringstream key;
  for (const auto s : sizes) key << s << ',';
  key << options.device() << options.dtype();
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = tensors_.find(key.str());
  if (it != tensors_.end()) return it->second;
  // A normal tensor even when first asked for under InferenceMode, so a training pass may use it later.
  c10::InferenceMode normal_tensor(false);
  torch::NoGradGuard no_grad;
  auto value = make();
  tensors_.emplace(key.str(), value);
  return value;
}

void ConstantCache::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  tensors_.clear();
}

}  // namespace mlg_stereo
