// The nodelet mlg_stereo/stereo_depth: a thin shell around StereoDepthNode.
#include <memory>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "mlg_stereo/ros/stereo_depth_node.hpp"

namespace mlg_stereo {
namespace stereo_node {

class StereoDepthNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    node_ = std::make_unique<StereoDepthNode>(getNodeHandle(), getPrivateNodeHandle(), getName());
    // A failed start has already logged a fatal error naming its cause; the manager and its other nodelets
    // keep running, this one publishes only its diagnostics.
    if (!node_->start()) NODELET_FATAL("stereo_depth is not running (see the error above)");
  }

  std::unique_ptr<StereoDepthNode> node_;
};

}  // namespace stereo_node
}  // namespace mlg_stereo

PLUGINLIB_EXPORT_CLASS(mlg_stereo::stereo_node::StereoDepthNodelet, nodelet::Nodelet)
