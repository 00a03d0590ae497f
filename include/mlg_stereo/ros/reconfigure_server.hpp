// Dynamic reconfigure for StereoDepth.cfg, speaking dynamic_reconfigure's protocol (the ~set_parameters service,
// latched ~parameter_descriptions and ~parameter_updates), so rqt_reconfigure, dynparam and the Python client
// work unchanged. Why not dynamic_reconfigure::Server: it clamps a request to the .cfg range before the
// callback sees it, so a node cannot tell the user that "iterations 500" became 64. This server names each
// value it clamps, from the launch file and at run time alike, then clamps exactly as the library does.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <boost/thread/recursive_mutex.hpp>
#include <dynamic_reconfigure/Reconfigure.h>
#include <ros/node_handle.h>

#include "mlg_stereo/StereoDepthConfig.h"

namespace mlg_stereo {
namespace ros1 {

// One note per int/double parameter of `config` outside the .cfg range, e.g.
// "parameter /ns/node/iterations = 500 is outside [1, 64]; using 64". `ns` prefixes the names.
std::vector<std::string> out_of_range_notes(const StereoDepthConfig& config, const std::string& ns);

class ReconfigureServer {
 public:
  // config: already clamped, changed in place by the callback (the adjusted values are published back);
  // level: the .cfg level bits of what changed (~0 at start); clamped: out_of_range_notes of the request.
  using Callback = std::function<void(StereoDepthConfig& config, uint32_t level, const std::vector<std::string>& clamped)>;

  // Reads the initial values from the parameter server under `nh` (the launch file's <param>s).
  ReconfigureServer(boost::recursive_mutex& mutex, const ros::NodeHandle& nh);
  ReconfigureServer(const ReconfigureServer&) = delete;
  ReconfigureServer& operator=(const ReconfigureServer&) = delete;

  // Installs the callback and calls it once with the initial values and their notes.
  void set_callback(Callback callback);

 private:
  bool on_set_parameters(dynamic_reconfigure::Reconfigure::Request& request,
                         dynamic_reconfigure::Reconfigure::Response& response);
  void call(StereoDepthConfig& config, uint32_t level, const std::vector<std::string>& clamped);
  void publish(const StereoDepthConfig& config);

  boost::recursive_mutex& mutex_;
  ros::NodeHandle nh_;
  ros::ServiceServer set_service_;
  ros::Publisher descriptions_pub_;
  ros::Publisher updates_pub_;
  Callback callback_;
  StereoDepthConfig config_;
  std::vector<std::string> initial_notes_;
};

}  // namespace ros1
}  // namespace mlg_stereo
