// Publishes one rectified stereo pair from two image files, with camera_info built from a few numbers, at a
// steady rate: the input of launch/demo.launch. Stamps of the four messages are identical (ExactTime).
#include <string>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

namespace {

struct PairCalibration {
  double fx, fy, cx_left, cx_right, cy, baseline;
};

sensor_msgs::CameraInfo make_info(const PairCalibration& c, double cx, double tx, const cv::Size& size,
                                  const std::string& frame) {
  sensor_msgs::CameraInfo info;
  info.header.frame_id = frame;
  info.width = static_cast<uint32_t>(size.width);
  info.height = static_cast<uint32_t>(size.height);
  info.distortion_model = "plumb_bob";
  info.D.assign(5, 0.0);  // the images are rectified already
  info.K = {c.fx, 0, cx, 0, c.fy, c.cy, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  // P[3] = -fx * B for the right camera (stereo_msgs / camera_info convention).
  info.P = {c.fx, 0, cx, tx, 0, c.fy, c.cy, 0, 0, 0, 1, 0};
  return info;
}

cv::Mat read_image(const std::string& path) {
  const cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) ROS_FATAL("stereo_pair_publisher: cannot read image '%s'", path.c_str());
  return image;
}

std::string encoding_of(const cv::Mat& image) {
  if (image.channels() == 1) return image.depth() == CV_16U ? "mono16" : "mono8";
  return image.channels() == 4 ? "bgra8" : "bgr8";
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "stereo_pair_publisher");
  ros::NodeHandle nh, pnh("~");
  std::string left_path, right_path, frame;
  double rate = 2.0;
  pnh.param<std::string>("left", left_path, "");
  pnh.param<std::string>("right", right_path, "");
  pnh.param<std::string>("frame_id", frame, "stereo_left_optical_frame");
  pnh.param("rate", rate, 2.0);
  const cv::Mat left = read_image(left_path), right = read_image(right_path);
  if (left.empty() || right.empty()) return 1;

  PairCalibration c{};
  pnh.param("fx", c.fx, 1000.0);
  pnh.param("fy", c.fy, c.fx);
  pnh.param("cx_left", c.cx_left, left.cols / 2.0);
  pnh.param("cx_right", c.cx_right, c.cx_left);
  pnh.param("cy", c.cy, left.rows / 2.0);
  pnh.param("baseline", c.baseline, 0.1);

  std_msgs::Header header;
  header.frame_id = frame;
  const auto left_msg = cv_bridge::CvImage(header, encoding_of(left), left).toImageMsg();
  const auto right_msg = cv_bridge::CvImage(header, encoding_of(right), right).toImageMsg();
  auto left_info = make_info(c, c.cx_left, 0.0, left.size(), frame);
  auto right_info = make_info(c, c.cx_right, -c.fx * c.baseline, right.size(), frame);

  auto pub_left = nh.advertise<sensor_msgs::Image>("left/image_rect", 1);
  auto pub_right = nh.advertise<sensor_msgs::Image>("right/image_rect", 1);
  auto pub_left_info = nh.advertise<sensor_msgs::CameraInfo>("left/camera_info", 1);
  auto pub_right_info = nh.advertise<sensor_msgs::CameraInfo>("right/camera_info", 1);
  ROS_INFO("stereo_pair_publisher: %s + %s (%dx%d) at %.1f Hz", left_path.c_str(), right_path.c_str(), left.cols,
           left.rows, rate);

  ros::Rate loop(rate > 0 ? rate : 2.0);
  while (ros::ok()) {
    // Fresh copies: a published message must not change afterwards (intra-process subscribers share it).
    const ros::Time stamp = ros::Time::now();
    auto l = boost::make_shared<sensor_msgs::Image>(*left_msg);
    auto r = boost::make_shared<sensor_msgs::Image>(*right_msg);
    l->header.stamp = r->header.stamp = stamp;
    left_info.header.stamp = right_info.header.stamp = stamp;
    pub_left_info.publish(left_info);
    pub_right_info.publish(right_info);
    pub_left.publish(l);
    pub_right.publish(r);
    ros::spinOnce();
    loop.sleep();
  }
  return 0;
}
