#include "mlg_stereo/training/sample_source.hpp"

#include <sstream>
#include <stdexcept>

namespace mlg_stereo {

std::string GeneratedSamples::describe() const {
  const auto& o = generator_.options();
  std::ostringstream s;
  s << "generated scenes " << o.width << "x" << o.height << ", disparity " << o.min_disparity << ".."
    << o.max_disparity << " px";
  if (o.ground_probability > 0.0) s << ", realistic mix";
  if (o.photos) s << ", photo textures from " << o.photos->source;
  return s.str();
}

MixedSamples::MixedSamples(std::vector<std::shared_ptr<const SampleSource>> sources) : sources_(std::move(sources)) {
  if (sources_.empty()) throw std::invalid_argument("MixedSamples: no sources");
}

StereoSample MixedSamples::sample(uint64_t index) const {
  const auto n = sources_.size();
  return sources_[index % n]->sample(index / n);
}

std::string MixedSamples::describe() const {
  std::string out;
  for (const auto& s : sources_) out += (out.empty() ? "" : " + ") + s->describe();
  return out;
}

}  // namespace mlg_stereo
