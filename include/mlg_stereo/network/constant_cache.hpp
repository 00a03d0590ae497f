// Tensors that depend on a frame's size and not on its content (sine grids, interpolated position tables):
// made on the first frame of a size and reused, rather than rebuilt on every forward pass. clear() when what
// they derive from changes (new weights).
#pragma once

#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace mlg_stereo {

class ConstantCache {
 public:
  // The tensor for (sizes, options), made by `make` the first time. Safe from several threads.
  torch::Tensor get(const std::vector<int64_t>& sizes, const torch::TensorOptions& options,
                    const std::function<torch::Tensor()>& make);
  void clear();

 private:
  std::mutex mutex_;
  std::map<std::string, torch::Tensor> tensors_;
};

}  // namespace mlg_stereo
