// The photo texture bank: which files it takes, how it reduces them, and its errors.
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/data/texture_bank_loader.hpp"
#include "synthetic_pairs.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;

cv::Mat noise_image(int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  cv::randu(m, 0, 255);
  return m;
}

TEST(TextureBank, TakesColourPhotosReducesLargeOnesSkipsMapsAndFlatImages) {
  test::ScratchDir dir;
  fs::create_directories(dir.path() / "a" / "sub");
  write_image(dir.file("a/brick.jpg"), noise_image(640, 320));      // reduced to 320 x 160
  write_image(dir.file("a/sub/wood.png"), noise_image(64, 48));     // kept as it is
  write_image(dir.file("a/brick_norm.png"), noise_image(64, 64));   // normal map: not a colour texture
  write_image(dir.file("a/flat.png"), cv::Mat(64, 64, CV_8UC3, cv::Scalar(90, 90, 90)));  // no contrast
  write_image(dir.file("a/tiny.png"), noise_image(20, 20));         // too small
  test::write_file(dir.file("a/broken.jpg"), "not an image");      // undecodable: skipped
  const TextureBank bank = load_texture_bank({dir.file("a")});
  ASSERT_EQ(bank.images.size(), 2u);
  EXPECT_EQ(bank.images[0].sizes().vec(), (std::vector<int64_t>{3, 160, 320}));  // a/brick.jpg sorts first
  EXPECT_EQ(bank.images[1].sizes().vec(), (std::vector<int64_t>{3, 48, 64}));
  EXPECT_EQ(bank.images[0].scalar_type(), torch::kByte);
  EXPECT_NE(bank.source.find("2 images"), std::string::npos) << bank.source;
}

TEST(TextureBank, RgbOrderAndErrorsNameTheFolder) {
  test::ScratchDir dir;
  fs::create_directories(dir.path() / "c");
  cv::Mat bgr = noise_image(40, 40);
  bgr.at<cv::Vec3b>(0, 0) = cv::Vec3b(10, 20, 30);  // B, G, R
  write_image(dir.file("c/x.png"), bgr);
  const auto image = load_texture_bank({dir.file("c")}).images.at(0);
  EXPECT_EQ(image[0][0][0].item<uint8_t>(), 30);  // R first
  EXPECT_EQ(image[2][0][0].item<uint8_t>(), 10);
  fs::create_directories(dir.path() / "none");
  try {
    load_texture_bank({dir.file("none")});
    FAIL() << "an empty folder must be an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(dir.file("none")), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_texture_bank({dir.file("missing")}), std::runtime_error);
}

}  // namespace
}  // namespace mlg_stereo
