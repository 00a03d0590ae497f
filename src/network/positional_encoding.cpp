#include "mlg_stereo/network/positional_encoding.hpp"

#include <cmath>

namespace mlg_stereo {

torch::Tensor sine_encoding_1d(const torch::Tensor& positions, int64_t n) {
  TORCH_CHECK(n % 2 == 0, "sine_encoding_1d: width must be even, got ", n);
  auto j = torch::arange(n / 2, positions.options().dtype(torch::kFloat32));
  auto omega = torch::exp(j * (-2.0 * std::log(10000.0) / static_cast<double>(n)));  // n/2
  auto phase = positions.to(torch::kFloat32).unsqueeze(-1) * omega;                  // S x n/2
  return torch::cat({torch::sin(phase), torch::cos(phase)}, -1).to(positions.scalar_type());
}

torch::Tensor sine_encoding_2d(const torch::Tensor& x, const torch::Tensor& y, int64_t n) {
  TORCH_CHECK(n % 4 == 0, "sine_encoding_2d: width must be a multiple of 4, got ", n);
  return torch::cat({sine_encoding_1d(x, n / 2), sine_encoding_1d(y, n / 2)}, -1);
}

}  // namespace mlg_stereo
