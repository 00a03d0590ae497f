// stereo_depth_node: the same node as the nodelet, in its own process. Exits non-zero when it cannot start
// (missing or broken model, bad parameters), so that launch files and supervisors see the failure.
#include <ros/ros.h>

#include "mlg_stereo/ros/stereo_depth_node.hpp"

int main(int argc, char** argv) {
  ros::init(argc, argv, "stereo_depth");
  ros::NodeHandle nh;
  ros::NodeHandle private_nh("~");
  mlg_stereo::ros1::StereoDepthNode node(nh, private_nh, ros::this_node::getName());
  if (!node.start()) return 1;
  ros::spin();
  return 0;
}
