#include "mlg_stereo/network/dinov2_layer_scale.hpp"

namespace mlg_stereo {

Dinov2LayerScaleImpl::Dinov2LayerScaleImpl(int64_t dim, double init) {
  gamma = register_parameter("gamma", torch::full({dim}, init));
}

}  // namespace mlg_stereo
