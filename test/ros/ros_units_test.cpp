// The ROS layer's pieces that need no master: input validation, message packing, settings, the worker slot,
// the sync monitor and the per-frame pipeline (with a fake matcher, so the expected values are exact).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>
#include <limits>
#include <thread>
#include <vector>

#include <boost/any.hpp>
#include <boost/make_shared.hpp>
#include <sensor_msgs/point_cloud2_iterator.h>

#include "mlg_stereo/StereoDepthConfig.h"
#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/matchers/stereo_matcher.hpp"
#include "mlg_stereo/matchers/stereo_stream.hpp"
#include "mlg_stereo/ros/camera_validation.hpp"
#include "mlg_stereo/ros/depth_pipeline.hpp"
#include "mlg_stereo/ros/frame_settings.hpp"
#include "mlg_stereo/ros/inference_worker.hpp"
#include "mlg_stereo/ros/message_conversion.hpp"
#include "mlg_stereo/ros/sync_monitor.hpp"

namespace ms = mlg_stereo::ros1;

namespace {

const ms::InputTopics kTopics{"/s/left/image_rect", "/s/left/camera_info", "/s/right/image_rect",
                              "/s/right/camera_info"};

sensor_msgs::Image image(uint32_t w, uint32_t h, const std::string& encoding = "mono8") {
  sensor_msgs::Image m;
  m.width = w;
  m.height = h;
  m.encoding = encoding;
  m.step = w * ms::bytes_per_pixel(encoding);
  m.data.assign(static_cast<size_t>(m.step) * h, 0);
  m.header.frame_id = "cam";
  return m;
}

sensor_msgs::CameraInfo info(uint32_t w, uint32_t h, double cx, double tx) {
  sensor_msgs::CameraInfo i;
  i.width = w;
  i.height = h;
  i.header.frame_id = "cam";
  i.P = {100, 0, cx, tx, 0, 100, 30, 0, 0, 0, 1, 0};
  return i;
}

struct Pair {
  sensor_msgs::Image li = image(64, 48), ri = image(64, 48);
  sensor_msgs::CameraInfo lc = info(64, 48, 32, 0), rc = info(64, 48, 28, -10);  // B = 0.1 m
  ms::InputCheck check() const { return ms::check_stereo_inputs(li, lc, ri, rc, kTopics); }
};

// Returns a constant raw disparity (and a confidence ramp), so the pipeline's arithmetic is checkable.
class FakeMatcher : public mlg_stereo::StereoMatcher {
 public:
  explicit FakeMatcher(float d) : d_(d) {}
  std::string name() const override { return "fake"; }
  mlg_stereo::MatchResult match(const cv::Mat& l, const cv::Mat&, const mlg_stereo::MatchOptions& o) override {
    last_size = l.size();
    mlg_stereo::MatchResult r;
    r.disparity = cv::Mat(l.size(), CV_32FC1, cv::Scalar(d_));
    r.confidence = cv::Mat(l.size(), CV_32FC1, cv::Scalar(0.8));
    r.max_disparity_used = o.max_disparity;
    return r;
  }
  cv::Size last_size;

 private:
  float d_;
};

}  // namespace

TEST(CameraValidation, AcceptsConsistentPairAndReadsCalibration) {
  const ms::InputCheck c = Pair().check();
  ASSERT_TRUE(c.ok) << c.reason;
  EXPECT_DOUBLE_EQ(c.calibration.fx, 100);
  EXPECT_DOUBLE_EQ(c.calibration.baseline_m, 0.1);
  EXPECT_DOUBLE_EQ(c.calibration.doffs(), 4.0);
}

TEST(CameraValidation, NamesTopicAndReasonOfEachFault) {
  struct Case {
    const char* what;
    std::function<void(Pair&)> spoil;
    std::string topic, code;
  };
  const std::vector<Case> cases = {
      {"encoding", [](Pair& p) { p.li.encoding = "yuv422"; }, kTopics.left_image, "image"},
      {"short data", [](Pair& p) { p.ri.data.resize(10); }, kTopics.right_image, "image"},
      {"size pair", [](Pair& p) { p.ri = image(32, 48); p.rc.width = 32; }, kTopics.right_image, "size_pair"},
      {"info size", [](Pair& p) { p.lc.width = 640; }, kTopics.left_info, "info_size"},
      {"uncalibrated", [](Pair& p) { p.rc.P = {}; }, kTopics.right_info, "projection"},
      {"fx", [](Pair& p) { p.rc.P[0] = 120; }, kTopics.right_info, "fx"},
      {"fy", [](Pair& p) { p.rc.P[5] = 120; }, kTopics.right_info, "fy"},
      {"cy", [](Pair& p) { p.rc.P[6] = 31; }, kTopics.right_info, "cy"},
      {"baseline", [](Pair& p) { p.rc.P[3] = 10; }, kTopics.right_info, "baseline"},
      {"encoding pair", [](Pair& p) { p.ri = image(64, 48, "rgb8"); }, kTopics.right_image, "encoding_pair"},
  };
  for (const auto& c : cases) {
    Pair p;
    c.spoil(p);
    const ms::InputCheck r = p.check();
    EXPECT_FALSE(r.ok) << c.what;
    EXPECT_EQ(r.topic, c.topic) << c.what << ": " << r.reason;
    EXPECT_EQ(r.code, c.code) << c.what << ": " << r.reason;
    EXPECT_FALSE(r.reason.empty()) << c.what;
  }
}

// ZED- and RealSense-style drivers: each camera in its own optical frame. Accepted with a warning.
TEST(CameraValidation, SeparateRightOpticalFrameIsAcceptedWithAWarning) {
  Pair p;
  p.rc.header.frame_id = "cam_right_optical";
  const ms::InputCheck r = p.check();
  EXPECT_TRUE(r.ok) << r.reason;
  EXPECT_NE(r.warning.find("cam_right_optical"), std::string::npos) << r.warning;
  EXPECT_NE(r.warning.find("ignored"), std::string::npos) << r.warning;
  EXPECT_TRUE(Pair().check().warning.empty());
}

TEST(MessageConversion, ConvertsEveryEncodingToMatcherTypes) {
  const std::vector<std::pair<std::string, int>> cases = {
      {"mono8", CV_8UC1}, {"mono16", CV_16UC1}, {"rgb8", CV_8UC3},
      {"bgr8", CV_8UC3},  {"rgba8", CV_8UC4},   {"bgra8", CV_8UC4}};
  for (const auto& [encoding, type] : cases) {
    auto msg = boost::make_shared<sensor_msgs::Image>(image(8, 4, encoding));
    msg->data[0] = 10;  // first byte: R for rgb*, B for bgr*
    const cv::Mat m = ms::image_to_mat(msg);
    EXPECT_EQ(m.type(), type) << encoding;
    EXPECT_EQ(m.size(), cv::Size(8, 4)) << encoding;
    if (encoding == "rgb8") {
      EXPECT_EQ(m.at<cv::Vec3b>(0, 0)[2], 10);  // now BGR
    }
    if (encoding == "bgr8") {
      EXPECT_EQ(m.at<cv::Vec3b>(0, 0)[0], 10);
    }
  }
  auto bad = boost::make_shared<sensor_msgs::Image>(image(8, 4, "32FC1"));
  EXPECT_THROW(ms::image_to_mat(bad), std::invalid_argument);
}

TEST(MessageConversion, DisparityFieldsAndValidWindowAfterSize) {
  cv::Mat d(10, 20, CV_32FC1, cv::Scalar(std::nanf("")));
  d(cv::Rect(5, 2, 6, 3)).setTo(7.0);
  ms::DisparityFields f{100, 0.1, -4, 60, 1.0 / 16};
  std_msgs::Header h;
  h.frame_id = "cam";
  h.stamp = ros::Time(12, 34);
  const auto msg = ms::make_disparity_msg(h, d, f);
  EXPECT_EQ(msg->image.encoding, "32FC1");
  EXPECT_EQ(msg->image.header.stamp, h.stamp);
  EXPECT_EQ(msg->image.width, 20u);
  EXPECT_EQ(msg->valid_window.x_offset, 5u);
  EXPECT_EQ(msg->valid_window.y_offset, 2u);
  EXPECT_EQ(msg->valid_window.width, 6u);
  EXPECT_EQ(msg->valid_window.height, 3u);
  const float* px = reinterpret_cast<const float*>(msg->image.data.data());
  EXPECT_FLOAT_EQ(px[0], -5.0f);  // invalid: below min_disparity
  EXPECT_FLOAT_EQ(px[2 * 20 + 5], 7.0f);
}

TEST(MessageConversion, Depth16UsesMillimetresAndZeroForInvalid) {
  cv::Mat z = (cv::Mat_<float>(1, 4) << 0.5f, std::nanf(""), 70.0f, 1.2345f);
  const auto msg = ms::make_depth_msg(std_msgs::Header(), z, "16UC1");
  ASSERT_EQ(msg->encoding, "16UC1");
  const auto* mm = reinterpret_cast<const uint16_t*>(msg->data.data());
  EXPECT_EQ(mm[0], 500);
  EXPECT_EQ(mm[1], 0);
  EXPECT_EQ(mm[2], 0);  // beyond 65.535 m
  EXPECT_EQ(mm[3], 1235);
}

TEST(MessageConversion, CloudIsOrganisedDecimatedAndColoured) {
  cv::Mat points(5, 7, CV_32FC3, cv::Scalar(1, 2, 3));
  points.at<cv::Vec3f>(0, 2) = cv::Vec3f(std::nanf(""), std::nanf(""), std::nanf(""));
  cv::Mat bgr(5, 7, CV_8UC3, cv::Scalar(10, 20, 30));
  const auto cloud = ms::make_cloud_msg(std_msgs::Header(), points, bgr, 2);
  EXPECT_EQ(cloud->height, 3u);
  EXPECT_EQ(cloud->width, 4u);
  EXPECT_EQ(cloud->point_step, 32u);
  EXPECT_FALSE(cloud->is_dense);
  sensor_msgs::PointCloud2ConstIterator<float> x(*cloud, "x");
  sensor_msgs::PointCloud2ConstIterator<uint8_t> r(*cloud, "r"), b(*cloud, "b");
  EXPECT_FLOAT_EQ(*x, 1.0f);
  EXPECT_TRUE(std::isnan(*(x + 1)));  // (row 0, column 2)
  EXPECT_EQ(*r, 30);
  EXPECT_EQ(*b, 10);
}

// What the node publishes comes back as the values it was made from (depth_snapshot stores them).
TEST(MessageConversion, MessagesConvertBackToTheirValues) {
  cv::Mat d(4, 6, CV_32FC1, cv::Scalar(std::nanf("")));
  d.at<float>(1, 2) = -3.5f;  // negative but inside the range when cx_l - cx_r > 0
  d.at<float>(3, 5) = 40.25f;
  const auto disparity = ms::disparity_from_msg(*ms::make_disparity_msg(std_msgs::Header(), d, {100, 0.1, -4, 60, 1.0 / 16}));
  EXPECT_FLOAT_EQ(disparity.at<float>(1, 2), -3.5f);
  EXPECT_FLOAT_EQ(disparity.at<float>(3, 5), 40.25f);
  EXPECT_TRUE(std::isnan(disparity.at<float>(0, 0)));
  EXPECT_EQ(cv::countNonZero(disparity == disparity), 2);  // NaN != NaN: exactly two valid pixels

  cv::Mat z = (cv::Mat_<float>(1, 3) << 0.5f, std::nanf(""), 2.25f);
  const cv::Mat mm = ms::depth_from_msg(*ms::make_depth_msg(std_msgs::Header(), z, "16UC1"));
  EXPECT_FLOAT_EQ(mm.at<float>(0, 0), 0.5f);
  EXPECT_TRUE(std::isnan(mm.at<float>(0, 1)));
  EXPECT_FLOAT_EQ(mm.at<float>(0, 2), 2.25f);
  EXPECT_THROW(ms::depth_from_msg(image(2, 2, "mono8")), std::invalid_argument);

  cv::Mat points(3, 4, CV_32FC3), bgr(3, 4, CV_8UC3);
  cv::randu(points, -5.0, 5.0);
  cv::randu(bgr, 0, 255);
  cv::Mat p2, c2;
  ms::cloud_from_msg(*ms::make_cloud_msg(std_msgs::Header(), points, bgr, 1), &p2, &c2);
  EXPECT_EQ(cv::norm(points, p2, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(bgr, c2, cv::NORM_INF), 0.0);
  sensor_msgs::PointCloud2 xyz_only;
  sensor_msgs::PointCloud2Modifier(xyz_only).setPointCloud2FieldsByString(1, "xyz");
  EXPECT_THROW(ms::cloud_from_msg(xyz_only, &p2, &c2), std::invalid_argument);
}

TEST(FrameSettings, RangeInInputPixelsIsKeptAndOutOfRangeValuesReported) {
  ms::FrameSettings s;
  s.max_disparity = 100;  // input pixels: any value in range stands as given
  s.iterations = 99;
  std::vector<std::string> notes;
  ms::FrameSettings out = ms::sanitize_settings(s, &notes);
  EXPECT_EQ(out.max_disparity, 100);
  EXPECT_EQ(out.iterations, 64);
  EXPECT_EQ(notes.size(), 1u);
  s.iterations = 8;
  s.max_disparity = 5000;
  notes.clear();
  EXPECT_EQ(ms::sanitize_settings(s, &notes).max_disparity, 3072);
  EXPECT_EQ(notes.size(), 1u);
}

// The .cfg cannot include C++: the generated config is checked against the settings table here, both ways,
// so that a setting added to one and not the other fails.
TEST(FrameSettings, CfgAndTableHoldTheSameSettingsTypesDefaultsAndRanges) {
  using Config = mlg_stereo::StereoDepthConfig;
  const Config d = Config::__getDefault__(), lo = Config::__getMin__(), hi = Config::__getMax__();
  const auto number = [](const boost::any& v, const std::string& type) {
    if (type == "int") return static_cast<double>(boost::any_cast<int>(v));
    if (type == "bool") return boost::any_cast<bool>(v) ? 1.0 : 0.0;
    return boost::any_cast<double>(v);
  };
  std::set<std::string> in_cfg;
  for (const auto& p : Config::__getParamDescriptions__()) {
    in_cfg.insert(p->name);
    const mlg_stereo::SettingInfo* row = mlg_stereo::find_setting(p->name);
    ASSERT_NE(row, nullptr) << p->name << " is in cfg/StereoDepth.cfg but not in the settings table";
    // Diagnostics write 0 as the row's word ("off", "auto") exactly where the .cfg says what 0 does.
    EXPECT_EQ(!row->zero.empty(), p->description.find("0 = ") != std::string::npos) << p->name << ": zero word";
    const char* type = row->type == mlg_stereo::SettingType::Int ? "int"
                       : row->type == mlg_stereo::SettingType::Bool ? "bool" : "double";
    EXPECT_EQ(p->type, type) << p->name;
    boost::any value;
    p->getValue(d, value);
    EXPECT_DOUBLE_EQ(number(value, p->type), row->node_default) << p->name << ": default";
    if (p->type == "bool") continue;
    p->getValue(lo, value);
    EXPECT_DOUBLE_EQ(number(value, p->type), row->min) << p->name << ": min";
    p->getValue(hi, value);
    EXPECT_DOUBLE_EQ(number(value, p->type), row->max) << p->name << ": max";
  }
  for (const auto* table : {&mlg_stereo::match_setting_table(), &mlg_stereo::output_setting_table()}) {
    for (const auto& row : *table) EXPECT_TRUE(in_cfg.count(row.name)) << row.name << " is missing from the .cfg";
  }
  // The node starts from the table's node column, and the command line from its own.
  const ms::FrameSettings s;
  for (const auto* table : {&mlg_stereo::match_setting_table(), &mlg_stereo::output_setting_table()}) {
    for (const auto& row : *table) EXPECT_DOUBLE_EQ(ms::setting_value(s, row.name), row.node_default) << row.name;
  }
  EXPECT_EQ(mlg_stereo::MatchOptions().iterations, 32);
  EXPECT_EQ(s.iterations, 1);  // the live camera's (docs/training.md, "Iterations at the live settings")
}

// Every .cfg setting can be given on roslaunch's command line: stereo_depth.launch has an <arg> with the .cfg's
// default and passes it as the <param> of the same name. The network starts at the live scale, SGBM at the
// input's (roslaunch's $(eval)), with the model distilled for these settings.
TEST(FrameSettings, LaunchFileHasAnArgumentWithTheCfgDefaultForEverySetting) {
  std::ifstream file(std::string(MLG_STEREO_SOURCE_DIR) + "/launch/stereo_depth.launch");
  ASSERT_TRUE(file) << "launch/stereo_depth.launch";
  const std::string launch((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  auto arg_default = [&](const std::string& name) {
    const std::string key = "<arg name=\"" + name + "\" default=\"";
    const auto at = launch.find(key);
    if (at == std::string::npos) return std::string("(absent)");
    const auto from = at + key.size();
    return launch.substr(from, launch.find('"', from) - from);
  };
  const auto d = mlg_stereo::StereoDepthConfig::__getDefault__();
  for (const auto& p : mlg_stereo::StereoDepthConfig::__getParamDescriptions__()) {
    EXPECT_NE(launch.find("<param name=\"" + p->name + "\" value=\"$(arg " + p->name + ")\"/>"), std::string::npos)
        << p->name << " is not passed to the nodelet";
    const std::string given = arg_default(p->name);
    ASSERT_NE(given, "(absent)") << p->name << " has no launch argument";
    if (p->name == "input_scale") continue;
    boost::any value;
    p->getValue(d, value);
    if (p->type == "bool") {
      EXPECT_EQ(given, boost::any_cast<bool>(value) ? "true" : "false") << p->name;
    } else if (p->type == "int") {
      EXPECT_EQ(std::stoi(given), boost::any_cast<int>(value)) << p->name;
    } else {
      EXPECT_DOUBLE_EQ(std::stod(given), boost::any_cast<double>(value)) << p->name;
    }
  }
  char expected[80];
  std::snprintf(expected, sizeof(expected), "$(eval %.1f if backend == 'mlg' else 0.0)",
                mlg_stereo::live_camera::kInputScale);
  EXPECT_EQ(arg_default("input_scale"), expected);
  EXPECT_EQ(arg_default("model"), std::string("$(find mlg_stereo)/models/") + mlg_stereo::kLiveModelFile);
}

TEST(FrameSettings, ImpossibleDepthWindowIsRefusedAndThePreviousOneKept) {
  ms::FrameSettings previous;
  previous.min_depth = 0.5;
  previous.max_depth = 20.0;
  ms::FrameSettings s = previous;
  s.min_depth = 30.0;  // above max_depth: no pixel could ever be valid
  std::vector<std::string> notes;
  const ms::FrameSettings out = ms::sanitize_settings(s, &notes, previous);
  EXPECT_DOUBLE_EQ(out.min_depth, 0.5);
  EXPECT_DOUBLE_EQ(out.max_depth, 20.0);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("refused"), std::string::npos) << notes[0];
  s.min_depth = s.max_depth = 20.0;  // equal: refused too
  EXPECT_DOUBLE_EQ(ms::sanitize_settings(s, &notes, previous).min_depth, 0.5);
  s.min_depth = 1.0;  // a valid window is taken as given
  notes.clear();
  EXPECT_DOUBLE_EQ(ms::sanitize_settings(s, &notes, previous).min_depth, 1.0);
  EXPECT_TRUE(notes.empty());
}

TEST(FrameSettings, InputScaleZeroMeansAutomaticOthersAreClamped) {
  ms::FrameSettings s;
  s.input_scale = 0.0;
  std::vector<std::string> notes;
  EXPECT_EQ(ms::sanitize_settings(s, &notes).input_scale, 0.0);  // automatic
  EXPECT_TRUE(notes.empty());
  s.input_scale = 0.05;
  EXPECT_DOUBLE_EQ(ms::sanitize_settings(s, &notes).input_scale, 0.1);
  s.input_scale = std::nan("");
  EXPECT_DOUBLE_EQ(ms::sanitize_settings(s, &notes).input_scale, 0.1);
  EXPECT_EQ(notes.size(), 1u);  // NaN is replaced silently by the smallest scale
}

TEST(InferenceWorker, NewestFrameWinsAndStaleOnesAreCounted) {
  std::atomic<int> handled{0};
  std::atomic<bool> release{false};
  ms::InferenceWorker worker([&](const ms::StereoFrame&) {
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ++handled;
  });
  for (int i = 0; i < 5; ++i) {
    worker.submit(ms::StereoFrame{});
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  release = true;
  for (int i = 0; i < 200 && worker.processed() < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  worker.stop();
  EXPECT_EQ(worker.processed(), 2u);  // the one in progress and the newest
  EXPECT_EQ(worker.dropped(), 3u);
}

TEST(SyncMonitor, NamesTheSilentTopicOnceThenRepeatsLater) {
  ms::SyncMonitor m({"/a", "/b"}, 2.0, 30.0);
  const ros::WallTime t0(1000.0);
  m.reset(t0);
  for (int s = 0; s <= 3; ++s) m.on_message(0, ros::Time(5, 0), t0 + ros::WallDuration(s));
  auto r = m.check(t0 + ros::WallDuration(3.0));
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->missing_topic);
  EXPECT_NE(r->text.find("no message on /b"), std::string::npos) << r->text;
  m.on_message(0, ros::Time(6, 0), t0 + ros::WallDuration(3.5));
  EXPECT_FALSE(m.check(t0 + ros::WallDuration(4.0)).has_value());  // once per episode
  m.on_message(1, ros::Time(6, 1), t0 + ros::WallDuration(3.9));
  m.on_synchronized(t0 + ros::WallDuration(4.0));
  EXPECT_FALSE(m.check(t0 + ros::WallDuration(4.5)).has_value());
}

TEST(SyncMonitor, ReportsStampsWhenAllFlowButNeverMatch) {
  ms::SyncMonitor m({"/a", "/b"}, 1.0);
  const ros::WallTime t0(50.0);
  m.reset(t0);
  m.on_message(0, ros::Time(7, 0), t0 + ros::WallDuration(1.5));
  m.on_message(1, ros::Time(7, 1000), t0 + ros::WallDuration(1.5));
  const auto r = m.check(t0 + ros::WallDuration(1.6));
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->missing_topic);
  EXPECT_NE(r->text.find("7.000001000"), std::string::npos) << r->text;
}

TEST(DepthPipeline, InputScaleRescalesDisparityAndAppliesCxOffsetOnce) {
  mlg_stereo::StereoCalibration calib;
  calib.fx = calib.fy = 100;
  calib.cx_left = 40;
  calib.cx_right = 36;  // doffs = 4
  calib.cy = 30;
  calib.baseline_m = 0.1;
  FakeMatcher matcher(12.0f);  // at half resolution: d_raw = 24 input pixels
  ms::FrameSettings s;
  s.input_scale = 0.5;
  s.max_disparity = 128;  // input pixels: 64 matched
  ms::OutputDemand demand{true, true, true, true};
  const cv::Mat left(60, 80, CV_8UC1, cv::Scalar(0)), right = left.clone();
  const ms::DepthProducts p = ms::compute_depth_products(matcher, left, right, calib, s, demand);
  EXPECT_EQ(matcher.last_size, cv::Size(40, 30));
  EXPECT_EQ(p.disparity.size(), left.size());
  EXPECT_DOUBLE_EQ(p.scale_back, 2.0);
  EXPECT_DOUBLE_EQ(p.max_disparity_used, 128.0);
  EXPECT_FLOAT_EQ(p.disparity.at<float>(10, 50), 20.0f);       // d = 24 - 4
  EXPECT_NEAR(p.depth.at<float>(10, 50), 100 * 0.1 / 20, 1e-6);  // Z = f B / d
  EXPECT_TRUE(std::isnan(p.disparity.at<float>(10, 10)));      // x - d_raw < 0: not visible in the right image
  const cv::Vec3f pt = p.points.at<cv::Vec3f>(10, 50);
  EXPECT_NEAR(pt[0], (50 - 40) * 0.5 / 100, 1e-6);
  EXPECT_NEAR(pt[1], (10 - 30) * 0.5 / 100, 1e-6);
  EXPECT_FLOAT_EQ(p.confidence.at<float>(10, 50), 0.8f);
}

TEST(DepthPipeline, ConfidenceThresholdAndDepthLimitsInvalidate) {
  mlg_stereo::StereoCalibration calib;
  calib.fx = calib.fy = 100;
  calib.cx_left = calib.cx_right = 40;
  calib.cy = 30;
  calib.baseline_m = 0.1;
  FakeMatcher matcher(10.0f);  // Z = 1 m
  const cv::Mat left(60, 80, CV_8UC1, cv::Scalar(0)), right = left.clone();
  ms::OutputDemand demand{true, true, false, false};
  ms::FrameSettings s;
  s.confidence_threshold = 0.9;
  EXPECT_TRUE(std::isnan(ms::compute_depth_products(matcher, left, right, calib, s, demand).depth.at<float>(5, 50)));
  s.confidence_threshold = 0.0;
  s.max_depth = 0.5;
  EXPECT_TRUE(std::isnan(ms::compute_depth_products(matcher, left, right, calib, s, demand).disparity.at<float>(5, 50)));
  s.max_depth = 2.0;
  EXPECT_FLOAT_EQ(ms::compute_depth_products(matcher, left, right, calib, s, demand).depth.at<float>(5, 50), 1.0f);
}

// A matcher whose disparity is given per column: a scene with near, far, infinitely far and unmatched pixels.
class ColumnMatcher : public mlg_stereo::StereoMatcher {
 public:
  explicit ColumnMatcher(std::vector<float> columns) : columns_(std::move(columns)) {}
  std::string name() const override { return "columns"; }
  mlg_stereo::MatchResult match(const cv::Mat& left, const cv::Mat&, const mlg_stereo::MatchOptions& o) override {
    mlg_stereo::MatchResult r;
    r.disparity = cv::Mat(left.size(), CV_32FC1);
    for (int x = 0; x < left.cols; ++x) r.disparity.col(x).setTo(columns_[static_cast<size_t>(x) % columns_.size()]);
    r.max_disparity_used = o.max_disparity;
    return r;
  }

 private:
  std::vector<float> columns_;
};

TEST(DepthPipeline, Rep117InfinitiesForFarAndNearNaNForNoMatch) {
  mlg_stereo::StereoCalibration calib;
  calib.fx = calib.fy = 100;
  calib.cx_left = calib.cx_right = 40;
  calib.cy = 30;
  calib.baseline_m = 0.1;  // Z = 10 / d
  // Columns 20..24: d = 10 (1 m), 1 (10 m, beyond max), 0 (infinity), 50 (0.2 m, below min), NaN (no match).
  ColumnMatcher matcher({10.0f, 1.0f, 0.0f, 50.0f, std::nanf("")});
  ms::FrameSettings s;
  s.input_scale = 1.0;
  s.min_depth = 0.5;
  s.max_depth = 5.0;
  const cv::Mat left(60, 80, CV_8UC1, cv::Scalar(0)), right = left.clone();
  ms::OutputDemand demand{true, true, true, false};
  const ms::DepthProducts p = ms::compute_depth_products(matcher, left, right, calib, s, demand, true);
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_FLOAT_EQ(p.depth.at<float>(5, 60), 1.0f);   // x = 60: d 10
  EXPECT_EQ(p.depth.at<float>(5, 61), inf);          // 10 m > max_depth
  EXPECT_EQ(p.depth.at<float>(5, 62), inf);          // zero disparity
  EXPECT_EQ(p.depth.at<float>(5, 63), -inf);         // 0.2 m < min_depth
  EXPECT_TRUE(std::isnan(p.depth.at<float>(5, 64)));  // no match
  for (int x = 61; x <= 64; ++x) {
    EXPECT_TRUE(std::isnan(p.disparity.at<float>(5, x))) << x;  // no depth value: no disparity either
    EXPECT_TRUE(std::isnan(p.points.at<cv::Vec3f>(5, x)[2])) << x;  // and no point
    EXPECT_EQ(p.confidence.at<float>(5, x), 0.0f) << x;
  }
  const ms::DepthProducts nan_only = ms::compute_depth_products(matcher, left, right, calib, s, demand, false);
  for (int x = 61; x <= 64; ++x) EXPECT_TRUE(std::isnan(nan_only.depth.at<float>(5, x))) << x;
}
