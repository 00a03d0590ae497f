#include "mlg_stereo/ros/output_publishers.hpp"

namespace mlg_stereo {
namespace ros1 {

OutputPublishers::OutputPublishers(const ros::NodeHandle& nh, const std::function<void()>& on_change)
    : nh_(nh), it_(nh_) {
  const auto image_cb = [on_change](const image_transport::SingleSubscriberPublisher&) { on_change(); };
  const auto ros_cb = [on_change](const ros::SingleSubscriberPublisher&) { on_change(); };
  // Queue 1: a late subscriber wants the newest result, not a backlog.
  disparity_ = nh_.advertise<stereo_msgs::DisparityImage>("disparity", 1, ros_cb, ros_cb);
  depth_ = it_.advertiseCamera("depth/image_rect", 1, image_cb, image_cb, ros_cb, ros_cb);
  points_ = nh_.advertise<sensor_msgs::PointCloud2>("points2", 1, ros_cb, ros_cb);
  confidence_ = it_.advertise("confidence", 1, image_cb, image_cb);
  // rviz and image_view's image display cannot show stereo_msgs/DisparityImage.
  disparity_image_ = it_.advertise("disparity_image", 1, image_cb, image_cb);
}

OutputDemand OutputPublishers::demand() const {
  OutputDemand d;
  d.disparity = disparity_.getNumSubscribers() > 0;
  d.depth = depth_.getNumSubscribers() > 0;
  d.points = points_.getNumSubscribers() > 0;
  d.confidence = confidence_.getNumSubscribers() > 0;
  d.disparity_image = disparity_image_.getNumSubscribers() > 0;
  return d;
}

}  // namespace ros1
}  // namespace mlg_stereo
