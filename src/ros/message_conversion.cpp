#include "mlg_stereo/ros/message_conversion.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <boost/make_shared.hpp>
#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>

namespace mlg_stereo {
namespace ros1 {
namespace enc = sensor_msgs::image_encodings;
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

int cv_type_of(const std::string& encoding) {
  if (encoding == enc::MONO8) return CV_8UC1;
  if (encoding == enc::MONO16) return CV_16UC1;
  if (encoding == enc::RGB8 || encoding == enc::BGR8) return CV_8UC3;
  if (encoding == enc::RGBA8 || encoding == enc::BGRA8) return CV_8UC4;
  return -1;
}

bool host_is_big_endian() {
  const uint16_t probe = 1;
  uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 0;
}

}  // namespace

bool is_supported_encoding(const std::string& encoding) { return cv_type_of(encoding) >= 0; }

const char* supported_encodings_text() { return "mono8, mono16, rgb8, bgr8, rgba8 or bgra8"; }

int bytes_per_pixel(const std::string& encoding) {
  const int type = cv_type_of(encoding);
  return type < 0 ? 0 : static_cast<int>(CV_ELEM_SIZE(type));
}

cv::Mat image_to_mat(const sensor_msgs::ImageConstPtr& msg) {
  const int type = cv_type_of(msg->encoding);
  if (type < 0) throw std::invalid_argument("unsupported encoding '" + msg->encoding + "'");
  const size_t row = static_cast<size_t>(msg->width) * CV_ELEM_SIZE(type);
  if (msg->width == 0 || msg->height == 0 || msg->step < row ||
      msg->data.size() < static_cast<size_t>(msg->step) * msg->height) {
    throw std::invalid_argument("image buffer does not match width, height and step");
  }
  // The matchers only read their inputs, so wrapping the message's const buffer is safe.
  const cv::Mat view(static_cast<int>(msg->height), static_cast<int>(msg->width), type,
                     const_cast<uint8_t*>(msg->data.data()), msg->step);
  if (msg->encoding == enc::RGB8) {
    cv::Mat bgr;
    cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
    return bgr;
  }
  if (msg->encoding == enc::RGBA8) {
    cv::Mat bgra;
    cv::cvtColor(view, bgra, cv::COLOR_RGBA2BGRA);
    return bgra;
  }
  if (msg->encoding == enc::MONO16 && static_cast<bool>(msg->is_bigendian) != host_is_big_endian()) {
    cv::Mat swapped = view.clone();
    for (int y = 0; y < swapped.rows; ++y) {
      auto* p = swapped.ptr<uint16_t>(y);
      for (int x = 0; x < swapped.cols; ++x) p[x] = static_cast<uint16_t>((p[x] >> 8) | (p[x] << 8));
    }
    return swapped;
  }
  return view;
}

cv::Mat to_bgr8(const cv::Mat& image) {
  cv::Mat eight = image;
  if (image.depth() == CV_16U) image.convertTo(eight, CV_8U, 1.0 / 256.0);
  cv::Mat bgr;
  switch (eight.channels()) {
    case 1: cv::cvtColor(eight, bgr, cv::COLOR_GRAY2BGR); break;
    case 4: cv::cvtColor(eight, bgr, cv::COLOR_BGRA2BGR); break;
    default: bgr = eight; break;
  }
  return bgr;
}

stereo_msgs::DisparityImagePtr make_disparity_msg(const std_msgs::Header& header, const cv::Mat& disparity,
                                                  const DisparityFields& fields) {
  auto msg = boost::make_shared<stereo_msgs::DisparityImage>();
  msg->header = header;
  msg->f = static_cast<float>(fields.f);
  msg->T = static_cast<float>(fields.T);
  msg->min_disparity = static_cast<float>(fields.min_disparity);
  msg->max_disparity = static_cast<float>(fields.max_disparity);
  msg->delta_d = static_cast<float>(fields.delta_d);

  const cv::Mat valid = disparity == disparity;  // false exactly at NaN
  cv::Mat image = disparity.clone();
  image.setTo(cv::Scalar(fields.min_disparity - 1.0), ~valid);
  cv_bridge::CvImage(header, enc::TYPE_32FC1, image).toImageMsg(msg->image);

  // After the image (and so the size) exists: stereo_image_proc fills this before it knows the width.
  const cv::Rect box = cv::countNonZero(valid) > 0 ? cv::boundingRect(valid) : cv::Rect();
  msg->valid_window.x_offset = static_cast<uint32_t>(box.x);
  msg->valid_window.y_offset = static_cast<uint32_t>(box.y);
  msg->valid_window.width = static_cast<uint32_t>(box.width);
  msg->valid_window.height = static_cast<uint32_t>(box.height);
  msg->valid_window.do_rectify = false;
  return msg;
}

sensor_msgs::ImagePtr make_depth_msg(const std_msgs::Header& header, const cv::Mat& depth_m,
                                     const std::string& encoding) {
  if (encoding != enc::TYPE_16UC1) return cv_bridge::CvImage(header, enc::TYPE_32FC1, depth_m).toImageMsg();
  cv::Mat mm(depth_m.size(), CV_16UC1);
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* z = depth_m.ptr<float>(y);
    auto* out = mm.ptr<uint16_t>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      const double v = std::round(static_cast<double>(z[x]) * 1000.0);
      out[x] = (std::isfinite(v) && v >= 1.0 && v <= 65535.0) ? static_cast<uint16_t>(v) : 0;  // 0 = invalid
    }
  }
  return cv_bridge::CvImage(header, enc::TYPE_16UC1, mm).toImageMsg();
}

sensor_msgs::ImagePtr make_float_msg(const std_msgs::Header& header, const cv::Mat& image) {
  return cv_bridge::CvImage(header, enc::TYPE_32FC1, image).toImageMsg();
}

sensor_msgs::CameraInfoPtr make_depth_info(const std_msgs::Header& header, const sensor_msgs::CameraInfo& left) {
  auto info = boost::make_shared<sensor_msgs::CameraInfo>(left);
  info->header = header;
  return info;
}

sensor_msgs::PointCloud2Ptr make_cloud_msg(const std_msgs::Header& header, const cv::Mat& points,
                                           const cv::Mat& bgr, int decimation) {
  const int step = std::max(1, decimation);
  const int rows = (points.rows + step - 1) / step;
  const int cols = (points.cols + step - 1) / step;
  auto cloud = boost::make_shared<sensor_msgs::PointCloud2>();
  cloud->header = header;
  cloud->height = static_cast<uint32_t>(rows);
  cloud->width = static_cast<uint32_t>(cols);
  cloud->is_bigendian = false;
  cloud->is_dense = false;  // NaN points keep the cloud organised
  // Sizes the data for height x width points of 32 bytes (x, y, z, pad, rgb, pad), as stereo_image_proc.
  sensor_msgs::PointCloud2Modifier modifier(*cloud);
  modifier.setPointCloud2FieldsByString(2, "xyz", "rgb");

  sensor_msgs::PointCloud2Iterator<float> it_x(*cloud, "x"), it_y(*cloud, "y"), it_z(*cloud, "z");
  sensor_msgs::PointCloud2Iterator<uint8_t> it_r(*cloud, "r"), it_g(*cloud, "g"), it_b(*cloud, "b");
  for (int v = 0; v < points.rows; v += step) {
    const auto* p = points.ptr<cv::Vec3f>(v);
    const auto* c = bgr.ptr<cv::Vec3b>(v);
    for (int u = 0; u < points.cols; u += step) {
      *it_x = p[u][0];
      *it_y = p[u][1];
      *it_z = p[u][2];
      *it_r = c[u][2];
      *it_g = c[u][1];
      *it_b = c[u][0];
      ++it_x, ++it_y, ++it_z, ++it_r, ++it_g, ++it_b;
    }
  }
  return cloud;
}

cv::Mat disparity_from_msg(const stereo_msgs::DisparityImage& msg) {
  if (msg.image.encoding != enc::TYPE_32FC1) {
    throw std::invalid_argument("DisparityImage.image has encoding '" + msg.image.encoding + "', expected 32FC1");
  }
  cv::Mat d = cv_bridge::toCvCopy(msg.image, enc::TYPE_32FC1)->image;
  for (int y = 0; y < d.rows; ++y) {
    float* row = d.ptr<float>(y);
    for (int x = 0; x < d.cols; ++x) {
      if (!(row[x] >= msg.min_disparity)) row[x] = kNaN;  // the message marks invalid as min_disparity - 1
    }
  }
  return d;
}

cv::Mat depth_from_msg(const sensor_msgs::Image& msg) {
  if (msg.encoding == enc::TYPE_32FC1) return cv_bridge::toCvCopy(msg, enc::TYPE_32FC1)->image;
  if (msg.encoding != enc::TYPE_16UC1) {
    throw std::invalid_argument("depth image has encoding '" + msg.encoding + "', expected 32FC1 or 16UC1");
  }
  const cv::Mat mm = cv_bridge::toCvCopy(msg, enc::TYPE_16UC1)->image;
  cv::Mat metres(mm.size(), CV_32FC1);
  for (int y = 0; y < mm.rows; ++y) {
    const auto* in = mm.ptr<uint16_t>(y);
    float* out = metres.ptr<float>(y);
    for (int x = 0; x < mm.cols; ++x) out[x] = in[x] == 0 ? kNaN : static_cast<float>(in[x]) / 1000.0f;
  }
  return metres;
}

void cloud_from_msg(const sensor_msgs::PointCloud2& msg, cv::Mat* points, cv::Mat* bgr) {
  for (const char* field : {"x", "y", "z", "rgb"}) {
    const bool found = std::any_of(msg.fields.begin(), msg.fields.end(),
                                   [&](const sensor_msgs::PointField& f) { return f.name == field; });
    if (!found) throw std::invalid_argument(std::string("point cloud has no field '") + field + "'");
  }
  const int rows = static_cast<int>(msg.height), cols = static_cast<int>(msg.width);
  points->create(rows, cols, CV_32FC3);
  bgr->create(rows, cols, CV_8UC3);
  sensor_msgs::PointCloud2ConstIterator<float> it_x(msg, "x"), it_y(msg, "y"), it_z(msg, "z");
  sensor_msgs::PointCloud2ConstIterator<uint8_t> it_r(msg, "r"), it_g(msg, "g"), it_b(msg, "b");
  for (int v = 0; v < rows; ++v) {
    auto* p = points->ptr<cv::Vec3f>(v);
    auto* c = bgr->ptr<cv::Vec3b>(v);
    for (int u = 0; u < cols; ++u) {
      p[u] = cv::Vec3f(*it_x, *it_y, *it_z);
      c[u] = cv::Vec3b(*it_b, *it_g, *it_r);
      ++it_x, ++it_y, ++it_z, ++it_r, ++it_g, ++it_b;
    }
  }
}

}  // namespace ros1
}  // namespace mlg_stereo
