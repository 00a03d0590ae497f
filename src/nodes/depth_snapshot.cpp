// Stores the first synchronized disparity, depth and point cloud that the node publishes, then exits: the
// end of the README's main job (launch/demo.launch snapshot:=DIR) and a way to look at one frame of a live
// pipeline without rviz. Writes disparity.pfm (DisparityImage convention, NaN invalid), disparity_color.png,
// depth.pfm (metres as the message: NaN no match, ±Inf outside the depth limits) and cloud.ply (coloured,
// invalid points left out) into ~out_dir.
#include <filesystem>
#include <string>

#include <message_filters/subscriber.h>
#include <message_filters/time_synchronizer.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <stereo_msgs/DisparityImage.h>

#include "mlg_stereo/io/colormap.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/pfm.hpp"
#include "mlg_stereo/io/ply.hpp"
#include "mlg_stereo/ros/message_conversion.hpp"

namespace ms = mlg_stereo::ros1;

namespace {

class Snapshot {
 public:
  Snapshot(ros::NodeHandle& nh, std::string out_dir)
      : out_dir_(std::move(out_dir)),
        disparity_(nh, "disparity", 2),
        depth_(nh, "depth/image_rect", 2),
        points_(nh, "points2", 2),
        sync_(disparity_, depth_, points_, 10) {
    sync_.registerCallback(&Snapshot::on_frame, this);
  }
  bool done() const { return done_; }
  bool failed() const { return failed_; }

 private:
  void on_frame(const stereo_msgs::DisparityImageConstPtr& disparity, const sensor_msgs::ImageConstPtr& depth,
                const sensor_msgs::PointCloud2ConstPtr& cloud) {
    if (done_) return;
    done_ = true;
    try {
      write(*disparity, *depth, *cloud);
    } catch (const std::exception& e) {
      ROS_ERROR("depth_snapshot: cannot store the frame in '%s': %s", out_dir_.c_str(), e.what());
      failed_ = true;
    }
    ros::shutdown();
  }

  void write(const stereo_msgs::DisparityImage& disparity_msg, const sensor_msgs::Image& depth_msg,
             const sensor_msgs::PointCloud2& cloud_msg) {
    std::filesystem::create_directories(out_dir_);
    const auto out = [this](const char* name) { return (std::filesystem::path(out_dir_) / name).string(); };
    const cv::Mat disparity = ms::disparity_from_msg(disparity_msg);
    const cv::Mat depth = ms::depth_from_msg(depth_msg);
    cv::Mat points, bgr;
    ms::cloud_from_msg(cloud_msg, &points, &bgr);
    mlg_stereo::write_pfm(out("disparity.pfm"), disparity);
    // Colours from the smallest disparity up, so a negative DisparityImage range (cx_l > cx_r) still shows.
    const cv::Mat shifted = disparity - disparity_msg.min_disparity;
    mlg_stereo::write_image(out("disparity_color.png"), mlg_stereo::colorize_disparity(shifted));
    mlg_stereo::write_pfm(out("depth.pfm"), depth);
    const std::size_t n_points = mlg_stereo::write_ply(out("cloud.ply"), points, bgr);
    const auto n_depth = static_cast<std::size_t>(cv::countNonZero(depth == depth));  // NaN != NaN
    const double median = mlg_stereo::finite_quantile(depth, 0.5);
    ROS_INFO("depth_snapshot: frame %u.%09u (%ux%u, frame '%s') stored in %s: disparity.pfm, disparity_color.png, "
             "depth.pfm, cloud.ply (%zu points); valid depth %.1f %%, median depth %.3f m",
             depth_msg.header.stamp.sec, depth_msg.header.stamp.nsec, depth_msg.width, depth_msg.height,
             depth_msg.header.frame_id.c_str(), out_dir_.c_str(), n_points,
             100.0 * static_cast<double>(n_depth) / static_cast<double>(depth.total()), median);
  }

  std::string out_dir_;
  message_filters::Subscriber<stereo_msgs::DisparityImage> disparity_;
  message_filters::Subscriber<sensor_msgs::Image> depth_;
  message_filters::Subscriber<sensor_msgs::PointCloud2> points_;
  message_filters::TimeSynchronizer<stereo_msgs::DisparityImage, sensor_msgs::Image, sensor_msgs::PointCloud2> sync_;
  bool done_ = false;
  bool failed_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "depth_snapshot");
  ros::NodeHandle nh, pnh("~");
  std::string out_dir;
  double timeout_s = 600.0;
  pnh.param<std::string>("out_dir", out_dir, "snapshot");
  pnh.param("timeout", timeout_s, 600.0);
  Snapshot snapshot(nh, out_dir);
  ROS_INFO("depth_snapshot: waiting up to %.0f s for %s, %s and %s", timeout_s,
           nh.resolveName("disparity").c_str(), nh.resolveName("depth/image_rect").c_str(),
           nh.resolveName("points2").c_str());
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_s);
  while (ros::ok() && !snapshot.done() && ros::WallTime::now() < deadline) {
    ros::spinOnce();
    ros::WallDuration(0.05).sleep();
  }
  if (!snapshot.done()) {
    ROS_ERROR("depth_snapshot: no synchronized disparity, depth and points2 within %.0f s", timeout_s);
    return 1;
  }
  return snapshot.failed() ? 1 : 0;
}
