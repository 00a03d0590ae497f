// The nodelet mlg_stereo/stereo_depth: a thin shell around StereoDepthNode.
#include <memory>
#include <thread>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "mlg_stereo/ros/stereo_depth_node.hpp"

namespace mlg_stereo {
namespace ros1 {

class StereoDepthNodelet : public nodelet::Nodelet {
 public:
  ~StereoDepthNodelet() override {
    if (starter_.joinable()) starter_.join();  // a start in progress finishes before the node goes
    node_.reset();
  }

 private:
  void onInit() override {
    node_ = std::make_unique<StereoDepthNode>(getNodeHandle(), getPrivateNodeHandle(), getName());
    // Loading and warming up a model takes seconds: done off the manager's loading thread, so that the other
    // nodelets of the manager load meanwhile. A failed start is an error in the log and in diagnostics (the
    // node has already named its cause); the manager and its other nodelets keep running.
    starter_ = std::thread([this] {
      if (!node_->start()) NODELET_ERROR("stereo_depth is not running (see the error above)");
    });
  }

  std::unique_ptr<StereoDepthNode> node_;
  std::thread starter_;
};

}  // namespace ros1
}  // namespace mlg_stereo

PLUGINLIB_EXPORT_CLASS(mlg_stereo::ros1::StereoDepthNodelet, nodelet::Nodelet)
