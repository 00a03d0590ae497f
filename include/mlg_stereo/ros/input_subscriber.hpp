// The four inputs through image_transport and message_filters (ExactTime, or ApproximateTime on request),
// subscribed only while some output has a subscriber. Every message is also reported to a SyncMonitor so
// that a set that never forms can be explained.
#pragma once

#include <functional>
#include <memory>

#include <image_transport/image_transport.h>
#include <image_transport/subscriber_filter.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <ros/node_handle.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "mlg_stereo/ros/node_params.hpp"
#include "mlg_stereo/ros/stereo_frame.hpp"
#include "mlg_stereo/ros/sync_monitor.hpp"

namespace mlg_stereo {
namespace ros1 {

// Resolved names of left/image_rect, left/camera_info, right/image_rect, right/camera_info under nh.
InputTopics resolve_input_topics(const ros::NodeHandle& nh);

class InputSubscriber {
 public:
  using FrameCallback = std::function<void(StereoFrame)>;

  // nh: where left/image_rect etc. resolve; private_nh: where ~image_transport is read.
  InputSubscriber(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh, const StaticParams& params,
                  FrameCallback on_frame, SyncMonitor* monitor);

  void subscribe();
  void unsubscribe();
  bool subscribed() const { return subscribed_; }
  const InputTopics& topics() const { return topics_; }
  // The order SyncMonitor indices follow.
  static std::vector<std::string> monitor_order(const InputTopics& topics);

 private:
  using Image = sensor_msgs::Image;
  using Info = sensor_msgs::CameraInfo;
  using ExactPolicy = message_filters::sync_policies::ExactTime<Image, Info, Image, Info>;
  using ApproxPolicy = message_filters::sync_policies::ApproximateTime<Image, Info, Image, Info>;

  void on_set(const sensor_msgs::ImageConstPtr& left_image, const sensor_msgs::CameraInfoConstPtr& left_info,
              const sensor_msgs::ImageConstPtr& right_image, const sensor_msgs::CameraInfoConstPtr& right_info);
  void tap_inputs();
  void make_synchronizer();

  ros::NodeHandle nh_;
  ros::NodeHandle private_nh_;
  StaticParams params_;
  FrameCallback on_frame_;
  SyncMonitor* monitor_;
  InputTopics topics_;
  bool subscribed_ = false;

  image_transport::ImageTransport it_;
  image_transport::SubscriberFilter left_image_;
  message_filters::Subscriber<Info> left_info_;
  image_transport::SubscriberFilter right_image_;
  message_filters::Subscriber<Info> right_info_;
  std::unique_ptr<message_filters::Synchronizer<ExactPolicy>> exact_sync_;
  std::unique_ptr<message_filters::Synchronizer<ApproxPolicy>> approx_sync_;
};

}  // namespace ros1
}  // namespace mlg_stereo
