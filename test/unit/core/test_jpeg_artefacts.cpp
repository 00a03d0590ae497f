// The libtorch JPEG model (training/jpeg_artefacts) against a real codec: OpenCV's libjpeg at the same
// quality. The two decoders round differently, so they agree closely but not bit for bit; both lose more
// as the quality falls, and by about the same amount.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "mlg_stereo/training/jpeg_artefacts.hpp"
#include "mlg_stereo/training/scene_generator.hpp"

namespace mlg_stereo {
namespace {

cv::Mat to_bgr(const torch::Tensor& rgb) {
  const auto hwc = rgb.round().clamp(0, 255).to(torch::kU8).flip({0}).permute({1, 2, 0}).contiguous();
  return cv::Mat(static_cast<int>(hwc.size(0)), static_cast<int>(hwc.size(1)), CV_8UC3, hwc.data_ptr()).clone();
}

torch::Tensor from_bgr(const cv::Mat& bgr) {
  return torch::from_blob(bgr.data, {bgr.rows, bgr.cols, 3}, torch::kU8).permute({2, 0, 1}).flip({0}).to(torch::kFloat);
}

torch::Tensor libjpeg_round_trip(const torch::Tensor& rgb, int quality) {
  std::vector<uchar> bytes;
  cv::imencode(".jpg", to_bgr(rgb), bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
  return from_bgr(cv::imdecode(bytes, cv::IMREAD_COLOR));
}

double mse(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).pow(2).mean().item<double>(); }
double psnr(const torch::Tensor& a, const torch::Tensor& b) { return 10 * std::log10(255.0 * 255.0 / mse(a, b)); }

TEST(JpegArtefacts, AgreesWithLibjpegAtEachQuality) {
  SceneGeneratorOptions o;
  o.height = 101, o.width = 203;  // not multiples of 16: the padded border must not leak in
  const auto image = torch::round(SceneGenerator(o, 8).sample(0).left);
  double previous_loss = 0;
  for (int quality : {95, 75, 50, 30, 10}) {
    const auto ours = jpeg_round_trip(image, quality), theirs = libjpeg_round_trip(image, quality);
    ASSERT_EQ(ours.sizes(), image.sizes());
    const double ours_loss = mse(ours, image), theirs_loss = mse(theirs, image);
    std::cout << "[ jpeg     ] quality " << quality << ": PSNR to libjpeg " << psnr(ours, theirs) << " dB; MSE to the "
              << "original " << ours_loss << " (libjpeg " << theirs_loss << ")\n";
    EXPECT_GT(psnr(ours, theirs), 36.0) << "quality " << quality;
    EXPECT_NEAR(ours_loss, theirs_loss, 0.1 * theirs_loss) << "quality " << quality;
    EXPECT_GT(ours_loss, previous_loss) << "quality " << quality;
    previous_loss = ours_loss;
  }
  EXPECT_TRUE(torch::equal(jpeg_round_trip(image, 50), torch::round(jpeg_round_trip(image, 50))));
  EXPECT_THROW(jpeg_round_trip(image, 0), std::invalid_argument);
  EXPECT_THROW(jpeg_round_trip(image[0], 50), std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
