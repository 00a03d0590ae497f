#include "mlg_stereo/io/stereo_datasets.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "mlg_stereo/io/disparity_png.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/pfm.hpp"

namespace mlg_stereo {
namespace fs = std::filesystem;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

std::string existing_or_empty(const fs::path& p) { return is_file(p) ? p.string() : std::string(); }

void require_dir(const fs::path& root, StereoDatasetKind kind) {
  if (!is_dir(root)) throw std::runtime_error(to_string(kind) + " folder not found: " + root.string());
}

void require_entries(const std::vector<StereoDatasetEntry>& entries, const fs::path& root, StereoDatasetKind kind,
                     const std::string& layout) {
  if (entries.empty())
    throw std::runtime_error("no " + to_string(kind) + " pairs under " + root.string() + " (expected " + layout + ")");
}

std::vector<fs::path> sorted_subdirs(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Images with all colour channels equal (Middlebury 2001 stores grey as RGB) become single-channel.
cv::Mat collapse_equal_channels(const cv::Mat& image) {
  if (image.channels() < 3) return image;
  std::vector<cv::Mat> channels;
  cv::split(image, channels);
  for (int c = 1; c < 3; ++c)
    if (cv::countNonZero(channels[0] != channels[static_cast<size_t>(c)]) > 0) return image;
  return channels[0];
}

// ---- Middlebury 2001 --------------------------------------------------------------------------------------

struct GtEncoding {
  double scale = 1.0;
  double unknown = 0.0;
};

// datasets.xml holds `name "scale" "unknown"` lines inside <datasets>, plus XML comments.
std::map<std::string, GtEncoding> read_middlebury_scales(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("Middlebury 2001 scale file not found: " + file.string());
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string text = std::regex_replace(buffer.str(), std::regex("<!--[\\s\\S]*?-->"), " ");
  const auto begin = text.find("<datasets>");
  const auto end = text.find("</datasets>");
  if (begin == std::string::npos || end == std::string::npos || end < begin)
    throw std::runtime_error("no <datasets> element in " + file.string());
  text = text.substr(begin + 10, end - begin - 10);
  const std::regex line("([A-Za-z0-9_.\\-]+)\\s+\"([0-9.eE+\\-]+)\"\\s+\"([0-9.eE+\\-]+)\"");
  std::map<std::string, GtEncoding> out;
  for (std::sregex_iterator it(text.begin(), text.end(), line), last; it != last; ++it)
    out[(*it)[1].str()] = GtEncoding{std::stod((*it)[2].str()), std::stod((*it)[3].str())};
  return out;
}

std::vector<StereoDatasetEntry> list_middlebury2001(const fs::path& root) {
  const fs::path xml = root / "datasets.xml";
  const auto scales = read_middlebury_scales(xml);
  std::vector<StereoDatasetEntry> entries;
  for (const auto& dir : sorted_subdirs(root)) {
    if (!is_file(dir / "im2.png") || !is_file(dir / "im6.png")) continue;
    StereoDatasetEntry e;
    e.kind = StereoDatasetKind::Middlebury2001;
    e.name = dir.filename().string();
    e.left = (dir / "im2.png").string();
    e.right = (dir / "im6.png").string();
    e.disparity = existing_or_empty(dir / "disp2.png");
    e.nonocc = existing_or_empty(dir / "nonocc.png");
    if (!e.disparity.empty()) {
      const auto it = scales.find(e.name);
      if (it == scales.end()) throw std::runtime_error("scene " + e.name + " has no scale in " + xml.string());
      e.disparity_scale = it->second.scale;
      e.disparity_unknown_value = it->second.unknown;
    }
    entries.push_back(e);
  }
  return entries;
}

cv::Mat read_scaled_disparity(const StereoDatasetEntry& e) {
  const cv::Mat stored = collapse_equal_channels(read_image(e.disparity, cv::IMREAD_UNCHANGED));
  if (stored.channels() != 1 || (stored.depth() != CV_8U && stored.depth() != CV_16U))
    throw std::runtime_error("disparity image is not 8/16-bit grey (" + type_name(stored.type()) + "): " + e.disparity);
  cv::Mat disparity;
  stored.convertTo(disparity, CV_32F, 1.0 / e.disparity_scale);
  disparity.setTo(kNaN, stored == e.disparity_unknown_value);
  return disparity;
}

// ---- Scene Flow ---------------------------------------------------------------------------------------------

std::string sceneflow_name(const fs::path& relative) {
  // ".../left/0006.png" -> ".../0006": the side folder is implied.
  return (relative.parent_path().parent_path() / relative.stem()).generic_string();
}

std::string first_existing(const fs::path& root, const std::vector<std::string>& folders, const fs::path& relative) {
  for (const auto& folder : folders) {
    const auto p = root / folder / relative;
    if (is_file(p)) return p.string();
  }
  return {};
}

std::vector<StereoDatasetEntry> list_sceneflow(const fs::path& root, const StereoDatasetOptions& options) {
  std::vector<StereoDatasetEntry> entries;
  for (const auto& folder : {"frames_" + options.sceneflow_pass, "RGB_" + options.sceneflow_pass}) {
    const fs::path images = root / folder;
    if (!is_dir(images)) continue;
    for (const auto& f : fs::recursive_directory_iterator(images)) {
      const fs::path& p = f.path();
      if (!f.is_regular_file() || p.extension() != ".png" || p.parent_path().filename() != "left") continue;
      const fs::path relative = fs::relative(p, images);
      StereoDatasetEntry e;
      e.kind = StereoDatasetKind::SceneFlow;
      e.name = sceneflow_name(relative);
      e.left = p.string();
      e.right = (p.parent_path().parent_path() / "right" / p.filename()).string();
      e.disparity = existing_or_empty((root / "disparity" / relative).replace_extension(".pfm"));
      e.nonocc = first_existing(root, {"disparity_occlusions", "occlusion"}, relative);
      entries.push_back(e);
    }
  }
  return entries;
}

// Unknown is +inf in Middlebury 2014 and ETH3D; any non-finite value means unknown here.
void non_finite_to_nan(cv::Mat& disparity) {
  for (int r = 0; r < disparity.rows; ++r) {
    auto* row = disparity.ptr<float>(r);
    for (int c = 0; c < disparity.cols; ++c)
      if (!std::isfinite(row[c])) row[c] = kNaN;
  }
}

// 255 where the disparity is finite, 0 elsewhere.
cv::Mat finite_mask(const cv::Mat& disparity) {
  cv::Mat mask(disparity.size(), CV_8UC1);
  for (int r = 0; r < disparity.rows; ++r) {
    const auto* in = disparity.ptr<float>(r);
    auto* out = mask.ptr<uchar>(r);
    for (int c = 0; c < disparity.cols; ++c) out[c] = std::isfinite(in[c]) ? 255 : 0;
  }
  return mask;
}

cv::Mat read_pfm_disparity(const std::string& path) {
  cv::Mat disparity = read_pfm(path);
  if (disparity.type() != CV_32FC1) throw std::runtime_error("disparity PFM is not single-channel: " + path);
  non_finite_to_nan(disparity);
  return disparity;
}

// ---- MiddEval3, ETH3D ------------------------------------------------------------------------------------

bool is_two_view_scene(const fs::path& dir) { return is_file(dir / "im0.png") && is_file(dir / "im1.png"); }

// The `ndisp=N` line of a Middlebury/ETH3D calib.txt; 0 when the file or the line is absent. A line that is
// there but is no positive number is an error in the file, not a missing value.
int published_ndisp(const fs::path& calib) {
  if (!is_file(calib)) return 0;
  std::ifstream in(calib);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("ndisp=", 0) != 0) continue;
    try {
      size_t used = 0;
      const int n = std::stoi(line.substr(6), &used);
      if (n > 0) return n;
    } catch (const std::exception&) {
    }
    throw std::runtime_error(calib.string() + ": ndisp is not a positive number: '" + line + "'");
  }
  return 0;
}

// Scenes at <root>, <root>/<scene> or <root>/<split>/<scene>.
std::vector<StereoDatasetEntry> list_two_view(const fs::path& root, StereoDatasetKind kind) {
  std::vector<fs::path> scenes;
  if (is_two_view_scene(root)) scenes.push_back(root);
  for (const auto& dir : sorted_subdirs(root)) {
    if (is_two_view_scene(dir)) {
      scenes.push_back(dir);
      continue;
    }
    for (const auto& sub : sorted_subdirs(dir))
      if (is_two_view_scene(sub)) scenes.push_back(sub);
  }
  std::vector<StereoDatasetEntry> entries;
  for (const auto& dir : scenes) {
    StereoDatasetEntry e;
    e.kind = kind;
    e.name = dir == root ? dir.filename().string() : fs::relative(dir, root).generic_string();
    e.left = (dir / "im0.png").string();
    e.right = (dir / "im1.png").string();
    e.disparity = existing_or_empty(dir / "disp0GT.pfm");
    e.nonocc = existing_or_empty(dir / "mask0nocc.png");
    // ETH3D's calib.txt says ndisp = the image width: a bound, not the scene's range.
    if (kind == StereoDatasetKind::MiddEval3) e.published_range = published_ndisp(dir / "calib.txt");
    entries.push_back(e);
  }
  return entries;
}

// ---- KITTI ------------------------------------------------------------------------------------------------

struct KittiFolders {
  const char* left;
  const char* right;
  const char* occ;
  const char* noc;
};

KittiFolders kitti_folders(StereoDatasetKind kind) {
  if (kind == StereoDatasetKind::Kitti2012) return {"image_0", "image_1", "disp_occ", "disp_noc"};
  return {"image_2", "image_3", "disp_occ_0", "disp_noc_0"};
}

void list_kitti_split(const fs::path& split, const std::string& prefix, StereoDatasetKind kind,
                      std::vector<StereoDatasetEntry>& entries) {
  const auto folders = kitti_folders(kind);
  const fs::path left_dir = split / folders.left;
  for (const auto& f : fs::directory_iterator(left_dir)) {
    const std::string file = f.path().filename().string();
    // Only the reference frame: *_11.png is the second frame of the flow benchmark.
    if (!f.is_regular_file() || file.size() < 7 || file.compare(file.size() - 7, 7, "_10.png") != 0) continue;
    StereoDatasetEntry e;
    e.kind = kind;
    e.name = prefix + f.path().stem().string();
    e.left = f.path().string();
    e.right = (split / folders.right / file).string();
    e.disparity = existing_or_empty(split / folders.occ / file);
    e.nonocc = existing_or_empty(split / folders.noc / file);
    entries.push_back(e);
  }
}

std::vector<StereoDatasetEntry> list_kitti(const fs::path& root, StereoDatasetKind kind) {
  std::vector<StereoDatasetEntry> entries;
  const auto folders = kitti_folders(kind);
  if (is_dir(root / folders.left)) {
    list_kitti_split(root, "", kind, entries);
    return entries;
  }
  for (const char* split : {"training", "testing"})
    if (is_dir(root / split / folders.left)) list_kitti_split(root / split, std::string(split) + "/", kind, entries);
  return entries;
}

// ---- Image sequences without ground truth -------------------------------------------------------------------

// Karlsruhe's I1_<id>.png / I2_<id>.png in one folder, or left/<name> and right/<name> (rtabmap's sample).
std::vector<StereoDatasetEntry> list_sequence(const fs::path& root) {
  std::vector<StereoDatasetEntry> entries;
  const bool split = is_dir(root / "left") && is_dir(root / "right");
  for (const auto& f : fs::directory_iterator(split ? root / "left" : root)) {
    const std::string file = f.path().filename().string();
    StereoDatasetEntry e;
    e.kind = StereoDatasetKind::Sequence;
    if (split) {
      if (!is_file(root / "right" / file)) continue;
      e.name = f.path().stem().string();
      e.left = f.path().string();
      e.right = (root / "right" / file).string();
    } else {
      if (file.rfind("I1_", 0) != 0 || !is_file(root / ("I2_" + file.substr(3)))) continue;
      e.name = fs::path(file.substr(3)).stem().string();
      e.left = f.path().string();
      e.right = (root / ("I2_" + file.substr(3))).string();
    }
    entries.push_back(e);
  }
  return entries;
}

std::string layout_of(StereoDatasetKind kind, const StereoDatasetOptions& options) {
  switch (kind) {
    case StereoDatasetKind::Middlebury2001:
      return "datasets.xml and <scene>/im2.png, im6.png, disp2.png";
    case StereoDatasetKind::SceneFlow:
      return "frames_" + options.sceneflow_pass + "/.../left/*.png or RGB_" + options.sceneflow_pass + "/left/*.png";
    case StereoDatasetKind::MiddEval3:
    case StereoDatasetKind::Eth3dTwoView:
      return "[<split>/]<scene>/im0.png, im1.png";
    case StereoDatasetKind::Kitti2012:
      return "[training/]image_0/*_10.png, image_1/*_10.png";
    case StereoDatasetKind::Kitti2015:
      return "[training/]image_2/*_10.png, image_3/*_10.png";
    case StereoDatasetKind::Sequence:
      return "I1_<id>.png and I2_<id>.png, or left/<name> and right/<name>";
  }
  return {};
}

// The non-occlusion mask as 255/0, from whichever file the dataset publishes.
cv::Mat read_nonocc(const StereoDatasetEntry& e) {
  switch (e.kind) {
    case StereoDatasetKind::Kitti2012:
    case StereoDatasetKind::Kitti2015: {
      return finite_mask(read_disparity_png(e.nonocc));  // disp_noc has values exactly where not occluded
    }
    case StereoDatasetKind::SceneFlow: {
      const cv::Mat occlusion = read_image(e.nonocc, cv::IMREAD_GRAYSCALE);
      cv::Mat mask = occlusion == 0;
      return mask;
    }
    default: {
      const cv::Mat stored = collapse_equal_channels(read_image(e.nonocc, cv::IMREAD_UNCHANGED));
      if (stored.type() != CV_8UC1) throw std::runtime_error("mask is not 8-bit grey: " + e.nonocc);
      cv::Mat mask = stored == 255;  // MiddEval3: 128 occluded, 0 unknown
      return mask;
    }
  }
}

void check_same_size(const cv::Mat& image, const cv::Mat& reference, const std::string& path,
                     const std::string& reference_path) {
  if (image.size() != reference.size()) {
    std::ostringstream s;
    s << path << " is " << image.cols << "x" << image.rows << " but " << reference_path << " is " << reference.cols
      << "x" << reference.rows;
    throw std::runtime_error(s.str());
  }
}

}  // namespace

StereoDatasetKind parse_stereo_dataset_kind(const std::string& name) {
  static const std::map<std::string, StereoDatasetKind> kinds{
      {"middlebury2001", StereoDatasetKind::Middlebury2001}, {"sceneflow", StereoDatasetKind::SceneFlow},
      {"middeval3", StereoDatasetKind::MiddEval3},           {"kitti2012", StereoDatasetKind::Kitti2012},
      {"kitti2015", StereoDatasetKind::Kitti2015},           {"eth3d", StereoDatasetKind::Eth3dTwoView},
      {"sequence", StereoDatasetKind::Sequence}};
  const auto it = kinds.find(name);
  if (it == kinds.end())
    throw std::invalid_argument("unknown stereo dataset '" + name +
                                "' (expected middlebury2001, sceneflow, middeval3, kitti2012, kitti2015, eth3d or sequence)");
  return it->second;
}

std::string to_string(StereoDatasetKind kind) {
  switch (kind) {
    case StereoDatasetKind::Middlebury2001: return "middlebury2001";
    case StereoDatasetKind::SceneFlow: return "sceneflow";
    case StereoDatasetKind::MiddEval3: return "middeval3";
    case StereoDatasetKind::Kitti2012: return "kitti2012";
    case StereoDatasetKind::Kitti2015: return "kitti2015";
    case StereoDatasetKind::Eth3dTwoView: return "eth3d";
    case StereoDatasetKind::Sequence: return "sequence";
  }
  return "unknown";
}

std::vector<StereoDatasetEntry> list_stereo_dataset(StereoDatasetKind kind, const std::string& root_path,
                                                    const StereoDatasetOptions& options) {
  const fs::path root(root_path);
  require_dir(root, kind);
  std::vector<StereoDatasetEntry> entries;
  switch (kind) {
    case StereoDatasetKind::Middlebury2001: entries = list_middlebury2001(root); break;
    case StereoDatasetKind::SceneFlow: entries = list_sceneflow(root, options); break;
    case StereoDatasetKind::MiddEval3:
    case StereoDatasetKind::Eth3dTwoView: entries = list_two_view(root, kind); break;
    case StereoDatasetKind::Kitti2012:
    case StereoDatasetKind::Kitti2015: entries = list_kitti(root, kind); break;
    case StereoDatasetKind::Sequence: entries = list_sequence(root); break;
  }
  require_entries(entries, root, kind, layout_of(kind, options));
  std::sort(entries.begin(), entries.end(),
            [](const StereoDatasetEntry& a, const StereoDatasetEntry& b) { return a.name < b.name; });
  return entries;
}

StereoDatasetSample read_stereo_sample(const StereoDatasetEntry& e) {
  StereoDatasetSample s;
  s.name = e.name;
  s.left = collapse_equal_channels(read_image(e.left, cv::IMREAD_UNCHANGED));
  s.right = collapse_equal_channels(read_image(e.right, cv::IMREAD_UNCHANGED));
  check_same_size(s.right, s.left, e.right, e.left);
  if (!e.disparity.empty()) {
    switch (e.kind) {
      case StereoDatasetKind::Middlebury2001: s.disparity = read_scaled_disparity(e); break;
      case StereoDatasetKind::Kitti2012:
      case StereoDatasetKind::Kitti2015: s.disparity = read_disparity_png(e.disparity); break;
      default: s.disparity = read_pfm_disparity(e.disparity); break;
    }
    check_same_size(s.disparity, s.left, e.disparity, e.left);
  }
  if (!e.nonocc.empty()) {
    s.nonocc = read_nonocc(e);
    check_same_size(s.nonocc, s.left, e.nonocc, e.left);
  }
  return s;
}

int evaluation_disparity_range(const StereoDatasetEntry& entry, int image_width) {
  int range = entry.published_range;
  if (range <= 0) {
    switch (entry.kind) {
      case StereoDatasetKind::Middlebury2001: range = 32; break;
      case StereoDatasetKind::Kitti2012:
      case StereoDatasetKind::Kitti2015:
      case StereoDatasetKind::SceneFlow: range = 192; break;
      default: range = image_width / 8; break;
    }
  }
  const int rounded = (range + 15) / 16 * 16;
  const int image_limit = std::max(16, (image_width - 1) / 16 * 16);
  return std::clamp(rounded, 16, image_limit);
}

}  // namespace mlg_stereo
