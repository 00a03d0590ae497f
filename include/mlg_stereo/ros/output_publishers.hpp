// The outputs, each advertised with connection callbacks so that the node computes only what is listened
// to and drops its inputs when nothing is (stereo_image_proc's connectCb pattern).
#pragma once

#include <functional>

#include <image_transport/image_transport.h>
#include <ros/node_handle.h>
#include <ros/publisher.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <stereo_msgs/DisparityImage.h>

#include "mlg_stereo/ros/depth_pipeline.hpp"

namespace mlg_stereo {
namespace ros1 {

class OutputPublishers {
 public:
  // on_connection_change runs on the callback queue whenever a subscriber comes or goes.
  OutputPublishers(const ros::NodeHandle& nh, const std::function<void()>& on_connection_change);

  OutputDemand demand() const;

  void publish_disparity(const stereo_msgs::DisparityImagePtr& msg) const { disparity_.publish(msg); }
  void publish_depth(const sensor_msgs::ImagePtr& image, const sensor_msgs::CameraInfoPtr& info) const {
    depth_.publish(image, info);
  }
  void publish_points(const sensor_msgs::PointCloud2Ptr& msg) const { points_.publish(msg); }
  void publish_confidence(const sensor_msgs::ImagePtr& msg) const { confidence_.publish(msg); }
  void publish_disparity_image(const sensor_msgs::ImagePtr& msg) const { disparity_image_.publish(msg); }

 private:
  ros::NodeHandle nh_;
  image_transport::ImageTransport it_;
  ros::Publisher disparity_;
  image_transport::CameraPublisher depth_;
  ros::Publisher points_;
  image_transport::Publisher confidence_;
  image_transport::Publisher disparity_image_;
};

}  // namespace ros1
}  // namespace mlg_stereo
