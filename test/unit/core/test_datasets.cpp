// Dataset readers on the real samples in ../shared/data (skipped when absent) and on small synthetic KITTI and
// Middlebury 2001 trees written here: listing, sizes, ground-truth scale, unknown values, masks and errors.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "mlg_stereo/data/dataset_samples.hpp"
#include "mlg_stereo/io/disparity_png.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/io/stereo_datasets.hpp"
#include "synthetic_pairs.hpp"

namespace mlg_stereo {
namespace {

namespace fs = std::filesystem;
using test::ScratchDir;
using test::shared_data;

int64_t count_nan(const cv::Mat& m) {
  int64_t n = 0;
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) n += std::isnan(m.at<float>(r, c)) ? 1 : 0;
  return n;
}


TEST(StereoDatasets, Middlebury2001ScenesSizesAndScale) {
  MLG_REQUIRE_SHARED("middlebury2001");
  const auto entries = list_stereo_dataset(StereoDatasetKind::Middlebury2001, shared_data("middlebury2001"));
  const std::map<std::string, cv::Size> sizes{{"barn2", {430, 381}},    {"bull", {433, 381}},
                                              {"poster", {435, 383}},   {"sawtooth", {434, 380}},
                                              {"tsukuba", {384, 288}},  {"venus", {434, 383}}};
  ASSERT_EQ(entries.size(), sizes.size());
  for (const auto& e : entries) {
    ASSERT_TRUE(sizes.count(e.name)) << e.name;
    EXPECT_EQ(e.disparity_scale, e.name == "tsukuba" ? 16.0 : 8.0) << e.name;
    const auto s = read_stereo_sample(e);
    EXPECT_EQ(s.left.size(), sizes.at(e.name)) << e.name;
    EXPECT_EQ(s.right.size(), sizes.at(e.name)) << e.name;
    EXPECT_EQ(s.left.type(), CV_8UC3) << e.name;  // colour images stay colour
    ASSERT_EQ(s.disparity.type(), CV_32FC1) << e.name;
    EXPECT_EQ(s.disparity.size(), sizes.at(e.name)) << e.name;
    EXPECT_TRUE(s.nonocc.empty()) << e.name;
  }
  // Stored values (row 100, column 150): tsukuba 80, venus 29, barn2 31.
  const auto value_at = [&](size_t i) { return read_stereo_sample(entries[i]).disparity.at<float>(100, 150); };
  EXPECT_FLOAT_EQ(value_at(4), 80.f / 16.f);  // tsukuba
  EXPECT_FLOAT_EQ(value_at(5), 29.f / 8.f);   // venus
  EXPECT_FLOAT_EQ(value_at(0), 31.f / 8.f);   // barn2
  // tsukuba's ground truth has an unknown (0) border.
  EXPECT_GT(count_nan(read_stereo_sample(entries[4]).disparity), 0);
}

TEST(StereoDatasets, SceneFlowSampleOrientationAndMask) {
  MLG_REQUIRE_SHARED("sceneflow_sample");
  const auto entries = list_stereo_dataset(StereoDatasetKind::SceneFlow, shared_data("sceneflow_sample"));
  ASSERT_EQ(entries.size(), 1u);
  EXPECT_EQ(entries[0].name, "A-0032-0006");
  const auto s = read_stereo_sample(entries[0]);
  EXPECT_EQ(s.left.size(), cv::Size(960, 540));
  EXPECT_EQ(s.left.channels(), 4);  // stored as RGBA
  ASSERT_EQ(s.disparity.type(), CV_32FC1);
  EXPECT_EQ(count_nan(s.disparity), 0);
  ASSERT_EQ(s.nonocc.type(), CV_8UC1);
  const double nonocc_fraction = cv::countNonZero(s.nonocc) / static_cast<double>(s.nonocc.total());
  EXPECT_GT(nonocc_fraction, 0.5);
  EXPECT_LT(nonocc_fraction, 1.0);

  // With the rows in the right order, right(x - d) matches left(x) on non-occluded pixels far better than a
  // vertically flipped disparity does.
  cv::Mat left, right;
  cv::cvtColor(s.left, left, cv::COLOR_BGRA2GRAY);
  cv::cvtColor(s.right, right, cv::COLOR_BGRA2GRAY);
  const auto warp_error = [&](const cv::Mat& d) {
    double sum = 0;
    int64_t n = 0;
    for (int r = 0; r < d.rows; ++r)
      for (int c = 0; c < d.cols; ++c) {
        const int xr = static_cast<int>(std::lround(c - d.at<float>(r, c)));
        if (!s.nonocc.at<uchar>(r, c) || xr < 0 || xr >= d.cols) continue;
        sum += std::abs(left.at<uchar>(r, c) - right.at<uchar>(r, xr));
        ++n;
      }
    return sum / static_cast<double>(std::max<int64_t>(n, 1));
  };
  cv::Mat flipped;
  cv::flip(s.disparity, flipped, 0);
  const double error = warp_error(s.disparity);
  EXPECT_LT(error, 10.0);
  EXPECT_LT(2.0 * error, warp_error(flipped));
}

TEST(StereoDatasets, MiddEval3ImagesWithoutGroundTruth) {
  MLG_REQUIRE_SHARED("middeval3_q_images");
  const auto entries = list_stereo_dataset(StereoDatasetKind::MiddEval3, shared_data("middeval3_q_images"));
  ASSERT_EQ(entries.size(), 12u);
  EXPECT_EQ(entries[0].name, "Adirondack");
  const auto s = read_stereo_sample(entries[0]);
  EXPECT_EQ(s.left.size(), s.right.size());
  EXPECT_EQ(s.left.type(), CV_8UC3);
  EXPECT_TRUE(s.disparity.empty());
  EXPECT_TRUE(s.nonocc.empty());
}

TEST(StereoDatasets, Eth3dGreyStoredAsRgbBecomesGrey) {
  MLG_REQUIRE_SHARED("eth3d_two_view_images");
  const auto entries = list_stereo_dataset(StereoDatasetKind::Eth3dTwoView, shared_data("eth3d_two_view_images"));
  ASSERT_EQ(entries.size(), 27u);
  EXPECT_EQ(entries[0].name, "delivery_area_1l");
  const auto s = read_stereo_sample(entries[0]);
  EXPECT_EQ(s.left.type(), CV_8UC1);
  EXPECT_EQ(s.left.size(), cv::Size(942, 489));
}

// A two-pair KITTI 2015 tree: one with ground truth in training/, one without in testing/.
void write_kitti_2015(const fs::path& root) {
  for (const char* d : {"training/image_2", "training/image_3", "training/disp_occ_0", "training/disp_noc_0",
                        "testing/image_2", "testing/image_3"})
    fs::create_directories(root / d);
  cv::Mat image(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));
  for (const char* split : {"training", "testing"}) {
    write_image((root / split / "image_2" / "000000_10.png").string(), image);
    write_image((root / split / "image_3" / "000000_10.png").string(), image);
    write_image((root / split / "image_2" / "000000_11.png").string(), image);  // flow frame: not a pair
  }
  cv::Mat occ(4, 6, CV_32FC1, cv::Scalar(12.5f));
  occ.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  cv::Mat noc = occ.clone();
  noc.at<float>(1, 2) = std::numeric_limits<float>::quiet_NaN();  // occluded
  write_disparity_png((root / "training/disp_occ_0/000000_10.png").string(), occ);
  write_disparity_png((root / "training/disp_noc_0/000000_10.png").string(), noc);
}

TEST(StereoDatasets, Kitti2015SyntheticTree) {
  ScratchDir dir;
  write_kitti_2015(dir.path());
  const auto entries = list_stereo_dataset(StereoDatasetKind::Kitti2015, dir.path().string());
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[0].name, "testing/000000_10");
  EXPECT_EQ(entries[1].name, "training/000000_10");
  EXPECT_TRUE(read_stereo_sample(entries[0]).disparity.empty());
  const auto s = read_stereo_sample(entries[1]);
  ASSERT_EQ(s.disparity.type(), CV_32FC1);
  EXPECT_TRUE(std::isnan(s.disparity.at<float>(0, 0)));
  EXPECT_FLOAT_EQ(s.disparity.at<float>(2, 3), 12.5f);
  ASSERT_EQ(s.nonocc.type(), CV_8UC1);
  EXPECT_EQ(s.nonocc.at<uchar>(1, 2), 0);
  EXPECT_EQ(s.nonocc.at<uchar>(0, 0), 0);
  EXPECT_EQ(s.nonocc.at<uchar>(2, 3), 255);
  EXPECT_EQ(cv::countNonZero(s.nonocc), 22);
  // A split folder works as root too; 2012 folder names do not match a 2015 tree.
  EXPECT_EQ(list_stereo_dataset(StereoDatasetKind::Kitti2015, (dir.path() / "training").string()).size(), 1u);
  EXPECT_THROW(list_stereo_dataset(StereoDatasetKind::Kitti2012, dir.path().string()), std::runtime_error);
}

// Evaluation ranges: a scene's published ndisp wins, else the kind's default; multiples of 16 below the width.
TEST(StereoDatasets, EvaluationRangeFromCalibOrTheKindsDefault) {
  ScratchDir dir;
  const cv::Mat image(40, 300, CV_8UC1, cv::Scalar(7));
  for (const char* scene : {"a", "b", "c"}) {
    fs::create_directories(dir.path() / scene);
    write_image((dir.path() / scene / "im0.png").string(), image);
    write_image((dir.path() / scene / "im1.png").string(), image);
  }
  test::write_file((dir.path() / "a" / "calib.txt").string(), "cam0=[1 0 0; 0 1 0; 0 0 1]\nndisp=70\nisint=0\n");
  test::write_file((dir.path() / "c" / "calib.txt").string(), "ndisp=abc\n");
  EXPECT_NE(test::error_of([&] { list_stereo_dataset(StereoDatasetKind::MiddEval3, dir.path().string()); })
                .find("c/calib.txt: ndisp is not a positive number"),
            std::string::npos);
  fs::remove(dir.path() / "c" / "calib.txt");
  const auto entries = list_stereo_dataset(StereoDatasetKind::MiddEval3, dir.path().string());
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[0].published_range, 70);
  EXPECT_EQ(evaluation_disparity_range(entries[0], 300), 80);  // 70 rounded up to 16
  EXPECT_EQ(entries[1].published_range, 0);
  EXPECT_EQ(evaluation_disparity_range(entries[1], 300), 48);  // 300 / 8 = 37 -> 48
  EXPECT_EQ(evaluation_disparity_range(entries[0], 60), 48);   // below the width: (60 - 1) / 16 * 16
  // ETH3D writes ndisp = the image width into its calib.txt: not a range, so not read.
  const auto eth3d = list_stereo_dataset(StereoDatasetKind::Eth3dTwoView, dir.path().string());
  EXPECT_EQ(eth3d[0].published_range, 0);
  EXPECT_EQ(evaluation_disparity_range(eth3d[0], 300), 48);
  StereoDatasetEntry e;
  e.kind = StereoDatasetKind::Middlebury2001;
  EXPECT_EQ(evaluation_disparity_range(e, 434), 32);
  e.kind = StereoDatasetKind::Kitti2015;
  EXPECT_EQ(evaluation_disparity_range(e, 1242), 192);
  e.kind = StereoDatasetKind::SceneFlow;
  EXPECT_EQ(evaluation_disparity_range(e, 960), 192);
  e.kind = StereoDatasetKind::Sequence;
  EXPECT_EQ(evaluation_disparity_range(e, 1344), 176);  // 168 -> 176
  EXPECT_EQ(evaluation_disparity_range(e, 20), 16);     // never below 16
}

TEST(StereoDatasets, ErrorsNameTheFile) {
  ScratchDir dir;
  const std::string missing = dir.file("nowhere");
  EXPECT_NE(test::error_of([&] { list_stereo_dataset(StereoDatasetKind::MiddEval3, missing); }).find(missing),
            std::string::npos);

  // Middlebury 2001 scene without a scale entry: the message names datasets.xml.
  fs::create_directories(dir.path() / "mb" / "cones");
  test::write_file(dir.file("mb/datasets.xml"),
                   "<?xml version=\"1.0\"?>\n<opencv_storage>\n<datasets>\n<!-- name -->\n tsukuba \"16\" \"0\"\n"
                   "</datasets>\n</opencv_storage>\n");
  const cv::Mat grey(3, 3, CV_8UC1, cv::Scalar(40));
  for (const char* f : {"im2.png", "im6.png", "disp2.png"}) write_image(dir.file(std::string("mb/cones/") + f), grey);
  const std::string msg = test::error_of([&] { list_stereo_dataset(StereoDatasetKind::Middlebury2001, dir.file("mb")); });
  EXPECT_NE(msg.find("datasets.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("cones"), std::string::npos) << msg;

  // Missing right image: the read names it.
  fs::create_directories(dir.path() / "ev" / "scene");
  write_image(dir.file("ev/scene/im0.png"), grey);
  write_image(dir.file("ev/scene/im1.png"), grey);
  auto entries = list_stereo_dataset(StereoDatasetKind::MiddEval3, dir.file("ev"));
  ASSERT_EQ(entries.size(), 1u);
  fs::remove(dir.file("ev/scene/im1.png"));
  EXPECT_NE(test::error_of([&] { read_stereo_sample(entries[0]); }).find("im1.png"), std::string::npos);
}

TEST(StereoDatasets, SequencesInBothLayouts) {
  ScratchDir dir;
  const cv::Mat grey(4, 6, CV_8UC1, cv::Scalar(40));
  fs::create_directories(dir.path() / "k");
  for (const char* f : {"I1_000001.png", "I2_000001.png", "I1_000000.png", "I2_000000.png", "I1_000002.png"})
    write_image(dir.file(std::string("k/") + f), grey);  // frame 2 has no right image: left out
  const auto k = list_stereo_dataset(StereoDatasetKind::Sequence, dir.file("k"));
  ASSERT_EQ(k.size(), 2u);
  EXPECT_EQ(k[0].name, "000000");
  EXPECT_EQ(fs::path(k[1].right).filename(), "I2_000001.png");
  EXPECT_TRUE(read_stereo_sample(k[0]).disparity.empty());
  fs::create_directories(dir.path() / "lr" / "left");
  fs::create_directories(dir.path() / "lr" / "right");
  write_image(dir.file("lr/left/50.jpg"), grey);
  write_image(dir.file("lr/right/50.jpg"), grey);
  const auto lr = list_stereo_dataset(StereoDatasetKind::Sequence, dir.file("lr"));
  ASSERT_EQ(lr.size(), 1u);
  EXPECT_EQ(lr[0].name, "50");
  fs::create_directories(dir.path() / "empty");
  EXPECT_THROW(list_stereo_dataset(StereoDatasetKind::Sequence, dir.file("empty")), std::runtime_error);
}

TEST(StereoDatasets, KindNamesRoundTrip) {
  for (const auto kind : {StereoDatasetKind::Middlebury2001, StereoDatasetKind::SceneFlow, StereoDatasetKind::MiddEval3,
                          StereoDatasetKind::Kitti2012, StereoDatasetKind::Kitti2015, StereoDatasetKind::Eth3dTwoView,
                          StereoDatasetKind::Sequence})
    EXPECT_EQ(parse_stereo_dataset_kind(to_string(kind)), kind);
  EXPECT_THROW(parse_stereo_dataset_kind("kitti"), std::invalid_argument);
}

TEST(DatasetSamples, Middlebury2001AsATrainingSource) {
  MLG_REQUIRE_SHARED("middlebury2001");
  const auto source = DatasetSamples::from_spec("middlebury2001:" + shared_data("middlebury2001"), 3);
  ASSERT_EQ(source.size(), 6u);
  // One pass visits every scene once; tsukuba (384 x 288, the only one of that size) appears exactly once.
  int tsukuba = 0;
  for (uint64_t i = 0; i < 6; ++i) {
    const auto s = source.sample(i);
    ASSERT_EQ(s.left.dim(), 3);
    ASSERT_EQ(s.left.size(0), 3);
    ASSERT_EQ(s.disparity.sizes(), s.valid.sizes());
    EXPECT_GE(s.left.min().item<float>(), 0.0f);
    EXPECT_LE(s.left.max().item<float>(), 255.0f);
    EXPECT_TRUE(torch::isfinite(s.disparity).all().item<bool>());  // unknown -> 0 with valid 0
    EXPECT_LE(s.disparity.max().item<float>(), 21.0f);                // largest true disparity 20.1 px
    tsukuba += (s.left.size(2) == 384 && s.left.size(1) == 288) ? 1 : 0;
  }
  EXPECT_EQ(tsukuba, 1);
  // Deterministic per index (and per pass: index 10 is in the second pass's own order).
  const auto again = DatasetSamples::from_spec("middlebury2001:" + shared_data("middlebury2001"), 3);
  EXPECT_TRUE(torch::equal(again.sample(4).disparity, source.sample(4).disparity));
  EXPECT_TRUE(torch::equal(again.sample(10).left, source.sample(10).left));
}

TEST(DatasetSamples, SpecErrorsNameTheProblem) {
  EXPECT_NE(test::error_of([] { DatasetSamples::from_spec("middlebury2001", 0); }).find("KIND:ROOT"), std::string::npos);
  EXPECT_NE(test::error_of([] { DatasetSamples::from_spec("nosuch:/tmp", 0); }).find("nosuch"), std::string::npos);
  ScratchDir dir;
  EXPECT_NE(test::error_of([&] { DatasetSamples::from_spec("kitti2015:" + dir.file("absent"), 0); }).find("absent"),
            std::string::npos);
}

TEST(UnlabelledSamples, RangeOfNamesFromSeveralFoldersWithoutGroundTruth) {
  ScratchDir dir;
  fs::create_directories(dir.path() / "k");
  for (int i = 0; i < 5; ++i) {
    const cv::Mat grey(20, 30, CV_8UC1, cv::Scalar(10 * i));
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    write_image(dir.file(std::string("k/I1_") + name), grey);
    write_image(dir.file(std::string("k/I2_") + name), grey);
  }
  fs::create_directories(dir.path() / "lr" / "left");
  fs::create_directories(dir.path() / "lr" / "right");
  const cv::Mat colour(24, 32, CV_8UC3, cv::Scalar(200, 100, 50));
  write_image(dir.file("lr/left/50.png"), colour);
  write_image(dir.file("lr/right/50.png"), colour);
  const UnlabelledSamples source({"sequence:" + dir.file("k") + "@000001..000003", "sequence:" + dir.file("lr")}, 4);
  ASSERT_EQ(source.size(), 4u);  // frames 1, 2, 3 and the one colour pair
  std::map<int, int> seen;       // grey level (frame * 10) or 255 for the colour pair -> visits in one pass
  for (uint64_t i = 0; i < 4; ++i) {
    const auto s = source.sample(i);
    EXPECT_FALSE(s.labelled);
    EXPECT_EQ(s.valid.sum().item<double>(), 0.0);
    ASSERT_EQ(s.left.size(0), 3);
    ++seen[s.left.size(1) == 24 ? 255 : static_cast<int>(s.left[0][0][0].item<float>())];
  }
  EXPECT_EQ(seen, (std::map<int, int>{{10, 1}, {20, 1}, {30, 1}, {255, 1}}));
  EXPECT_NE(source.describe().find("3 pairs"), std::string::npos);
  EXPECT_NE(test::error_of([&] { UnlabelledSamples({"sequence:" + dir.file("k") + "@000007..000009"}, 0); })
                .find("000007..000009"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { UnlabelledSamples({"sequence:" + dir.file("k") + "@000001"}, 0); }).find("FIRST..LAST"),
            std::string::npos);
  EXPECT_NE(test::error_of([] { UnlabelledSamples({"karlsruhe"}, 0); }).find("KIND:ROOT"), std::string::npos);
}

}  // namespace
}  // namespace mlg_stereo
