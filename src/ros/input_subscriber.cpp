#include "mlg_stereo/ros/input_subscriber.hpp"

#include <boost/bind/bind.hpp>

namespace mlg_stereo {
namespace ros1 {
namespace {

// Same order as the synchronizer's inputs and SyncMonitor's indices.
enum Input : std::size_t { kLeftImage = 0, kLeftInfo = 1, kRightImage = 2, kRightInfo = 3 };

}  // namespace

InputTopics resolve_input_topics(const ros::NodeHandle& nh) {
  InputTopics t;
  t.left_image = nh.resolveName("left/image_rect");
  t.left_info = nh.resolveName("left/camera_info");
  t.right_image = nh.resolveName("right/image_rect");
  t.right_info = nh.resolveName("right/camera_info");
  return t;
}

std::vector<std::string> InputSubscriber::monitor_order(const InputTopics& t) {
  return {t.left_image, t.left_info, t.right_image, t.right_info};
}

InputSubscriber::InputSubscriber(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh,
                                 const StaticParams& params, FrameCallback on_frame, SyncMonitor* monitor)
    : nh_(nh), private_nh_(private_nh), params_(params), on_frame_(std::move(on_frame)), monitor_(monitor),
      topics_(resolve_input_topics(nh_)), it_(nh_) {
  tap_inputs();
  make_synchronizer();
}

void InputSubscriber::tap_inputs() {
  auto tap = [this](std::size_t index) {
    return [this, index](const auto& msg) { monitor_->on_message(index, msg->header.stamp, ros::WallTime::now()); };
  };
  left_image_.registerCallback(boost::function<void(const sensor_msgs::ImageConstPtr&)>(tap(kLeftImage)));
  right_image_.registerCallback(boost::function<void(const sensor_msgs::ImageConstPtr&)>(tap(kRightImage)));
  left_info_.registerCallback(boost::function<void(const sensor_msgs::CameraInfoConstPtr&)>(tap(kLeftInfo)));
  right_info_.registerCallback(boost::function<void(const sensor_msgs::CameraInfoConstPtr&)>(tap(kRightInfo)));
}

void InputSubscriber::make_synchronizer() {
  using namespace boost::placeholders;
  const auto callback = boost::bind(&InputSubscriber::on_set, this, _1, _2, _3, _4);
  const uint32_t queue = static_cast<uint32_t>(params_.queue_size);
  if (params_.approximate_sync) {
    ApproxPolicy policy(queue);
    if (params_.approximate_sync_max_interval > 0) {
      policy.setMaxIntervalDuration(ros::Duration(params_.approximate_sync_max_interval));
    }
    // As a const reference: a plain lvalue would select the constructor that takes five filters.
    const ApproxPolicy& configured = policy;
    approx_sync_ = std::make_unique<message_filters::Synchronizer<ApproxPolicy>>(
        configured, left_image_, left_info_, right_image_, right_info_);
    approx_sync_->registerCallback(callback);
  } else {
    exact_sync_ = std::make_unique<message_filters::Synchronizer<ExactPolicy>>(
        ExactPolicy(queue), left_image_, left_info_, right_image_, right_info_);
    exact_sync_->registerCallback(callback);
  }
}

void InputSubscriber::subscribe() {
  if (subscribed_) return;
  // ~image_transport in the private namespace selects the transport (raw, compressed, ...).
  const image_transport::TransportHints hints(params_.image_transport, ros::TransportHints(), private_nh_);
  const uint32_t queue = static_cast<uint32_t>(params_.queue_size);
  left_image_.subscribe(it_, "left/image_rect", queue, hints);
  left_info_.subscribe(nh_, "left/camera_info", queue);
  right_image_.subscribe(it_, "right/image_rect", queue, hints);
  right_info_.subscribe(nh_, "right/camera_info", queue);
  subscribed_ = true;
}

void InputSubscriber::unsubscribe() {
  if (!subscribed_) return;
  left_image_.unsubscribe();
  left_info_.unsubscribe();
  right_image_.unsubscribe();
  right_info_.unsubscribe();
  subscribed_ = false;
}

void InputSubscriber::on_set(const sensor_msgs::ImageConstPtr& left_image,
                             const sensor_msgs::CameraInfoConstPtr& left_info,
                             const sensor_msgs::ImageConstPtr& right_image,
                             const sensor_msgs::CameraInfoConstPtr& right_info) {
  monitor_->on_synchronized(ros::WallTime::now());
  on_frame_(StereoFrame{left_image, left_info, right_image, right_info, std::chrono::steady_clock::now()});
}

}  // namespace ros1
}  // namespace mlg_stereo
