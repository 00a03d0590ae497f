#include "mlg_stereo/ros/node_params.hpp"

#include <algorithm>

namespace mlg_stereo {
namespace ros1 {

std::string read_static_params(const ros::NodeHandle& nh, StaticParams* p) {
  MatcherSpec& m = p->matcher;
  nh.param<std::string>("backend", m.backend, "mlg");
  nh.param<std::string>("model", m.model, "");
  nh.param<std::string>("config", m.config, "");
  nh.param<std::string>("device", m.device, "cpu");
  nh.param<std::string>("precision", m.precision, "auto");
  nh.param("num_threads", m.num_threads, 0);
  nh.param<std::string>("sgbm_preset", m.sgbm_preset, m.sgbm_preset);  // both checked by create_matcher
  nh.param<std::string>("fusion_sgbm_preset", m.fusion_sgbm_preset, m.fusion_sgbm_preset);
  nh.param("queue_size", p->queue_size, 5);
  nh.param("approximate_sync", p->approximate_sync, false);
  nh.param("approximate_sync_max_interval", p->approximate_sync_max_interval, 0.0);
  nh.param<std::string>("image_transport", p->image_transport, "raw");
  nh.param<std::string>("depth_encoding", p->depth_encoding, "32FC1");
  nh.param("depth_rep117", p->depth_rep117, true);
  nh.param("sync_warning_timeout", p->sync_warning_timeout, 5.0);
  nh.param("warmup_width", p->warmup_width, 640);
  nh.param("warmup_height", p->warmup_height, 480);

  const auto& backends = matcher_backends();
  if (std::find(backends.begin(), backends.end(), m.backend) == backends.end()) {
    return "~backend '" + m.backend + "' is not one of " + matcher_backends_text();
  }
  if (p->depth_encoding != "32FC1" && p->depth_encoding != "16UC1") {
    return "~depth_encoding '" + p->depth_encoding + "' is not 32FC1 or 16UC1";
  }
  // 16UC1 has one invalid value (0) and no infinities: REP 117's values apply to 32FC1 only.
  if (p->depth_encoding != "32FC1") p->depth_rep117 = false;
  if (p->queue_size < 1) return "~queue_size must be >= 1";
  if (m.num_threads < 0) return "~num_threads must be >= 0 (0 = all cores)";
  if (p->approximate_sync_max_interval < 0) return "~approximate_sync_max_interval must be >= 0";
  if (!(p->sync_warning_timeout > 0)) return "~sync_warning_timeout must be > 0";
  if (p->warmup_width < 32 || p->warmup_height < 32) return "~warmup_width and ~warmup_height must be >= 32";
  return {};
}

}  // namespace ros1
}  // namespace mlg_stereo
