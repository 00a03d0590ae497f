// Listing and reading the public stereo benchmarks in their published layouts, for evaluation:
//  - Middlebury 2001: <root>/<scene>/{im2.png, im6.png, disp2.png}; GT scale per scene from <root>/datasets.xml
//    (lines `name "scale" "unknown"` inside <datasets>), disparity = value / scale, value == unknown -> NaN.
//  - Scene Flow: <root>/frames_<pass>/.../left/<frame>.png with <root>/disparity/.../left/<frame>.pfm (rows
//    bottom to top, handled by read_pfm); the flat sample layout <root>/RGB_<pass>/left/<frame>.png with
//    <root>/occlusion/left/<frame>.png (non-zero = occluded) is accepted too, as is disparity_occlusions/.
//  - MiddEval3 and ETH3D two-view: <root>[/<split>]/<scene>/{im0.png, im1.png, disp0GT.pfm (inf unknown),
//    mask0nocc.png (255 = non-occluded with GT)}.
//  - KITTI 2012 (image_0, image_1, disp_occ, disp_noc) and 2015 (image_2, image_3, disp_occ_0, disp_noc_0):
//    <root>[/training|/testing]/<folder>/<id>_10.png, 16-bit disparity / 256, 0 unknown.
//  - Sequences without ground truth ("sequence"): Karlsruhe's <root>/I1_<id>.png, I2_<id>.png (name <id>), or
//    <root>/left/<file> with <root>/right/<file> (name: the file's stem).
// Ground truth and masks are optional per pair (test splits, image-only copies): the sample then has them empty.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace mlg_stereo {

enum class StereoDatasetKind { Middlebury2001, SceneFlow, MiddEval3, Kitti2012, Kitti2015, Eth3dTwoView, Sequence };

// "middlebury2001", "sceneflow", "middeval3", "kitti2012", "kitti2015", "eth3d", "sequence"; parse throws
// std::invalid_argument listing these for anything else.
StereoDatasetKind parse_stereo_dataset_kind(const std::string& name);
std::string to_string(StereoDatasetKind kind);

struct StereoDatasetOptions {
  std::string sceneflow_pass = "cleanpass";  // or "finalpass"
};

struct StereoDatasetEntry {
  StereoDatasetKind kind = StereoDatasetKind::MiddEval3;
  std::string name;       // unique in the listing: "tsukuba", "TRAIN/A/0000/0006", "training/000000_10"
  std::string left, right;
  std::string disparity;  // left-view ground truth file, empty when absent
  std::string nonocc;     // mask file (or KITTI disp_noc) that gives the non-occluded pixels, empty when absent
  double disparity_scale = 1.0;          // Middlebury 2001: stored value = disparity * scale
  double disparity_unknown_value = 0.0;  // Middlebury 2001: stored value meaning "unknown"
  int published_range = 0;  // MiddEval3: `ndisp` of the scene's calib.txt, 0 when not published (ETH3D's
                            // calib.txt gives the image width there, so it is not read)
};

struct StereoDatasetSample {
  std::string name;
  cv::Mat left, right;  // as stored (8-bit grey, BGR or BGRA); files with equal colour channels become grey
  cv::Mat disparity;    // CV_32FC1 px, NaN unknown; empty without ground truth
  cv::Mat nonocc;       // CV_8UC1, 255 non-occluded with ground truth, 0 otherwise; empty when not published
};

// Entries sorted by name. Throws std::runtime_error naming the folder when it is missing or holds no pair in
// the expected layout, and naming datasets.xml when a Middlebury 2001 scale is missing.
std::vector<StereoDatasetEntry> list_stereo_dataset(StereoDatasetKind kind, const std::string& root,
                                                    const StereoDatasetOptions& options = {});

// Throws std::runtime_error naming the file that is missing or malformed.
StereoDatasetSample read_stereo_sample(const StereoDatasetEntry& entry);

// The disparity range (input px) that evaluation gives every backend on a pair when none is asked for, as
// the benchmarks' own scripts do: the scene's published ndisp (MiddEval3 calib.txt) where there is one, else the
// kind's default: Middlebury 2001 32 (quarter-size scenes, true disparities up to 20 px), KITTI 2012/2015 and
// Scene Flow 192 (the learned-stereo protocol), every other kind width / 8. Rounded up to a multiple of 16,
// at least 16, and never more than the image allows: at most the largest multiple of 16 below its width.
int evaluation_disparity_range(const StereoDatasetEntry& entry, int image_width);

}  // namespace mlg_stereo
