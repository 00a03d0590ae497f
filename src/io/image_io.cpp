#include "mlg_stereo/io/image_io.hpp"

#include <filesystem>
#include <stdexcept>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mlg_stereo {
namespace fs = std::filesystem;

namespace {

// Checks the cheap failure causes first so that the message says which one it is; imread alone only
// returns an empty Mat.
void check_readable_file(const std::string& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) throw std::runtime_error("image file not found: " + path);
  if (!fs::is_regular_file(status)) throw std::runtime_error("image path is not a regular file: " + path);
  if (fs::file_size(path, ec) == 0 || ec) throw std::runtime_error("image file is empty: " + path);
}

cv::Mat to_8bit_depth(const cv::Mat& image) {
  if (image.depth() == CV_8U) return image;
  cv::Mat out;
  // Full-range mapping, as cv_bridge converts mono16 to mono8.
  image.convertTo(out, CV_8U, 255.0 / 65535.0);
  return out;
}

void check_supported(const cv::Mat& image, const char* what) {
  const int t = image.type();
  if (image.empty()) throw std::invalid_argument(std::string(what) + ": empty image");
  if (t != CV_8UC1 && t != CV_8UC3 && t != CV_8UC4 && t != CV_16UC1) {
    throw std::invalid_argument(std::string(what) + ": unsupported image type " + type_name(t) +
                                " (expected 8UC1, 8UC3, 8UC4 or 16UC1)");
  }
}

}  // namespace

std::string type_name(int cv_type) {
  static const char* depths[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  const int depth = CV_MAT_DEPTH(cv_type);
  return std::string(depths[depth]) + "C" + std::to_string(CV_MAT_CN(cv_type));
}

cv::Mat read_image(const std::string& path, int imread_flags) {
  check_readable_file(path);
  cv::Mat image;
  try {
    image = cv::imread(path, imread_flags);
  } catch (const cv::Exception& e) {
    throw std::runtime_error("cannot decode image file " + path + ": " + e.what());
  }
  if (image.empty()) throw std::runtime_error("cannot decode image file (not an image or corrupt): " + path);
  return image;
}

void write_image(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    throw std::runtime_error("cannot write image file " + path + ": " + e.what());
  }
  if (!ok) throw std::runtime_error("cannot write image file: " + path);
}

cv::Mat resized(const cv::Mat& image, const cv::Size& size, int interpolation) {
  if (image.size() == size) return image;
  cv::Mat out;
  cv::resize(image, out, size, 0, 0, interpolation);
  return out;
}

cv::Mat to_grey8(const cv::Mat& image) {
  check_supported(image, "to_grey8");
  const cv::Mat img8 = to_8bit_depth(image);
  if (img8.channels() == 1) return img8;
  cv::Mat grey;
  cv::cvtColor(img8, grey, img8.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return grey;
}

cv::Mat to_bgr8(const cv::Mat& image) {
  check_supported(image, "to_bgr8");
  const cv::Mat img8 = to_8bit_depth(image);
  if (img8.channels() == 3) return img8;
  cv::Mat bgr;
  cv::cvtColor(img8, bgr, img8.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  return bgr;
}

}  // namespace mlg_stereo
