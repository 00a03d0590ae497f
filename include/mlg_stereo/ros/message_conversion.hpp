// sensor_msgs/stereo_msgs <-> cv::Mat. No maths beyond packing: values arrive already computed by the core.
#pragma once

#include <string>

#include <opencv2/core.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <stereo_msgs/DisparityImage.h>

namespace mlg_stereo {
namespace ros1 {

bool is_supported_encoding(const std::string& encoding);
const char* supported_encodings_text();

// Bytes per pixel of a supported encoding, 0 for others.
int bytes_per_pixel(const std::string& encoding);

// A matcher input: CV_8UC1 (mono8), CV_16UC1 (mono16), CV_8UC3 BGR (rgb8/bgr8) or CV_8UC4 BGRA (rgba8/bgra8).
// mono8/mono16/bgr8/bgra8 share the message's buffer (keep the message alive). Throws std::invalid_argument.
cv::Mat image_to_mat(const sensor_msgs::ImageConstPtr& msg);

// 8-bit BGR view of a matcher input, for the cloud's colour: mono replicated, mono16 scaled to 8 bits.
cv::Mat to_bgr8(const cv::Mat& image);

// Fixed fields of a DisparityImage (the image itself carries d = x_l - x_r - (cx_l - cx_r)).
struct DisparityFields {
  double f = 0;              // pixels
  double T = 0;              // metres, > 0
  double min_disparity = 0;  // range searched, in the message's convention
  double max_disparity = 0;
  double delta_d = 0;        // smallest step resolved
};

// disparity: CV_32FC1, NaN = invalid; invalid pixels are written as min_disparity - 1 (below the range, as
// stereo_image_proc does). valid_window is the bounding box of the valid pixels, computed from the final size.
stereo_msgs::DisparityImagePtr make_disparity_msg(const std_msgs::Header& header, const cv::Mat& disparity,
                                                  const DisparityFields& fields);

// REP 118: "32FC1" metres with NaN invalid, or "16UC1" millimetres with 0 invalid (and for > 65.535 m).
sensor_msgs::ImagePtr make_depth_msg(const std_msgs::Header& header, const cv::Mat& depth_m,
                                     const std::string& encoding);

sensor_msgs::ImagePtr make_float_msg(const std_msgs::Header& header, const cv::Mat& image);

// The left camera's info under the output header (identical stamp, left optical frame).
sensor_msgs::CameraInfoPtr make_depth_info(const std_msgs::Header& header, const sensor_msgs::CameraInfo& left);

// Organised cloud (x, y, z, rgb; 32-byte points as stereo_image_proc), every `decimation`-th row and column,
// is_dense = false, NaN where invalid. points: CV_32FC3; bgr: CV_8UC3 of the same size.
sensor_msgs::PointCloud2Ptr make_cloud_msg(const std_msgs::Header& header, const cv::Mat& points,
                                           const cv::Mat& bgr, int decimation);

// Back to cv::Mat, for tools that store what the node published (depth_snapshot). Throw std::invalid_argument
// naming the field or encoding when the message is not what the node publishes.
// DisparityImage -> CV_32FC1 in the message's convention, NaN where invalid (below min_disparity).
cv::Mat disparity_from_msg(const stereo_msgs::DisparityImage& msg);
// 32FC1 metres (NaN invalid) or 16UC1 millimetres (0 invalid) -> CV_32FC1 metres, NaN invalid.
cv::Mat depth_from_msg(const sensor_msgs::Image& msg);
// Organised x, y, z, rgb cloud -> CV_32FC3 points and CV_8UC3 BGR colours of height x width.
void cloud_from_msg(const sensor_msgs::PointCloud2& msg, cv::Mat* points, cv::Mat* bgr);

}  // namespace ros1
}  // namespace mlg_stereo
