#include "mlg_stereo/data/texture_bank_loader.hpp"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool is_colour_image(const fs::path& path) {
  const std::string ext = lower(path.extension().string());
  if (ext != ".jpg" && ext != ".jpeg" && ext != ".png" && ext != ".webp") return false;
  const std::string stem = lower(path.stem().string());
  for (const char* marker : {"norm", "bump", "gloss", "glow", "height", "spec", "luma", "mask", "_nm", "_local"}) {
    if (stem.find(marker) != std::string::npos) return false;
  }
  return true;
}

std::vector<fs::path> image_files(const std::string& folder) {
  if (!fs::is_directory(folder)) throw std::runtime_error("texture folder " + folder + ": not a directory");
  std::vector<fs::path> files;
  for (const auto& entry : fs::recursive_directory_iterator(folder)) {
    if (entry.is_regular_file() && is_colour_image(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// BGR(A)/grey 8-bit -> [3, H, W] uint8 RGB tensor, reduced to max_side; empty when rejected.
torch::Tensor to_texture(cv::Mat image, const TextureBankOptions& o) {
  if (image.empty() || image.depth() != CV_8U) return {};
  if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  if (std::min(image.cols, image.rows) < o.min_side) return {};
  const int side = std::max(image.cols, image.rows);
  if (side > o.max_side) {
    const double k = double(o.max_side) / side;
    cv::resize(image, image, cv::Size(), k, k, cv::INTER_AREA);
    if (std::min(image.cols, image.rows) < o.min_side) return {};  // a long strip
  }
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  cv::Scalar mean, stddev;
  cv::meanStdDev(grey, mean, stddev);
  if (stddev[0] < o.min_contrast) return {};
  cv::cvtColor(image, image, cv::COLOR_BGR2RGB);
  return torch::from_blob(image.data, {image.rows, image.cols, 3}, torch::kByte).permute({2, 0, 1}).contiguous();
}

}  // namespace

TextureBank load_texture_bank(const std::vector<std::string>& folders, const TextureBankOptions& options) {
  TextureBank bank;
  for (const auto& folder : folders) {
    const size_t before = bank.images.size();
    for (const auto& file : image_files(folder)) {
      if (bank.images.size() >= options.max_images) break;
      auto texture = to_texture(cv::imread(file.string(), cv::IMREAD_COLOR), options);
      if (texture.defined()) bank.images.push_back(texture);
    }
    if (bank.images.size() == before) throw std::runtime_error("texture folder " + folder + ": no usable image");
    bank.source += (bank.source.empty() ? "" : ", ") + folder + " (" + std::to_string(bank.images.size() - before) +
                   " images)";
  }
  return bank;
}

}  // namespace mlg_stereo
