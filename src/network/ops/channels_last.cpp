#include "mlg_stereo/network/ops/channels_last.hpp"

namespace mlg_stereo {

void convolutions_to_channels_last(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& p : module.parameters()) {
    if (p.dim() == 4) p.set_data(p.contiguous(at::MemoryFormat::ChannelsLast));
  }
}

}  // namespace mlg_stereo
