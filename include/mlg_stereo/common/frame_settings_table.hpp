// The per-frame settings, defined once. Each row gives a setting's C++ field, its defaults (the command line's
// and the node's), its range, unit, command-line flag and help; from it come MatchSettings (what MatchOptions
// and the node's FrameSettings hold), the CLI options of infer / eval / stream / bench, the node's dynamic
// reconfigure mapping and diagnostics, the stream's settings key and the report headers. cfg/StereoDepth.cfg
// repeats the rows for dynamic_reconfigure (a .cfg cannot include C++); a ROS unit test compares the two.
// Adding a setting: a row here, the stage that reads it, its .cfg line and its launch argument.
// Libtorch- and OpenCV-free.
#pragma once

#include <string>
#include <vector>

#include "mlg_stereo/common/setting_ranges.hpp"

namespace mlg_stereo {

// Columns: type, name, command line's default, node's default, min, max, unit, what 0 means where it is not a
// value ("auto", "off"; "" = 0 is a value), CLI flag ("" = none), help.
// A bool's flag turns it the other way from the default: "--no-FLAG" when the default is on, "--FLAG" when off.
// Settings the matchers and the stages after them read (MatchSettings).
#define MLG_STEREO_MATCH_SETTINGS(X)                                                                                  \
  X(int, iterations, 32, 1, ranges::kMinIterations, ranges::kMaxIterations, "", "", "iters",                          \
    "refinement iterations of iterative matchers (mlg), at most: fewer is faster; convergence_px may stop them "      \
    "earlier")                                                                                                        \
  X(int, max_disparity, 256, 256, ranges::kMinDisparityRange, ranges::kMaxDisparityRange, "input px", "", "max-disp", \
    "disparity search range in input-image pixels, from 0 (as stereo_image_proc's disparity_range)")                  \
  X(double, input_scale, 0.0, 0.0, 0.0, ranges::kMaxScale, "", "auto", "scale",                                       \
    "resize factor before matching (outputs stay at input resolution), at least 0.1; 0 = auto: the largest scale "    \
    "at which max_disparity fits the model's trained range")                                                          \
  X(int, refinement_radius, ranges::kDefaultRefinementRadius, ranges::kDefaultRefinementRadius, 0,                    \
    ranges::kMaxRefinementRadius, "matched px", "off", "refine",                                                     \
    "band refinement: half-width of the band around the estimate in which semi-global matching makes it precise; "    \
    "0 = off")                                                                                                        \
  X(bool, sgbm_fusion, true, true, 0, 1, "", "", "sgbm-fusion",                                                       \
    "SGBM fusion: where SGBM (the same range) answers and its census cost is clearly lower, take its disparity")      \
  X(bool, learned_refinement, true, true, 0, 1, "", "", "learned-refinement",                                         \
    "learned refinement: the model file's full-resolution network adds a residual of at most 4 px, where the file "   \
    "has one")                                                                                                        \
  X(bool, sgbm_averaging, false, true, 0, 1, "", "", "sgbm-averaging",                                              \
    "SGBM averaging: after the learned refinement, where the fusion's SGBM answers within 4 input px of the "         \
    "result and matches better by its census cost, the mean of the two (fewer errors above 1 px)")                    \
  X(bool, guided_upsampling, true, true, 0, 1, "", "", "guided-upsampling",                                           \
    "at a reduced input_scale, enlarge the disparity to the input's size guided by the full-size left image (edges "  \
    "where the image's are, no steps); off = nearest neighbour")                                                      \
  X(bool, refine_at_input_size, false, false, 0, 1, "", "", "refine-at-input-size",                                   \
    "at a reduced input_scale, run the SGBM fusion and the learned refinement after the upsampling, at the "          \
    "input's size: more precise, about 60 ms more a 640x480 frame on 2 cores")                                        \
  X(double, convergence_px, 0.0, 0.1, 0.0, ranges::kMaxConvergencePx, "input px", "off", "convergence",               \
    "stop iterating once an iteration moves the disparity by less than this on average; 0 = run every iteration")     \
  X(bool, warm_start, false, false, 0, 1, "", "", "warm-start",                                                       \
    "in a stream, start each frame's iterations from the previous frame's result while the stream is continuous")

// Settings of the node's outputs (the node's FrameSettings only; no CLI flag).
#define MLG_STEREO_OUTPUT_SETTINGS(X)                                                                            \
  X(double, min_depth, 0.0, 0.0, 0.0, ranges::kMaxMinDepth, "m", "", "", "depth below this is invalid")               \
  X(double, max_depth, 1000.0, 1000.0, ranges::kMinMaxDepth, ranges::kMaxMaxDepth, "m", "", "",                       \
    "depth above this is invalid")                                                                                    \
  X(double, confidence_threshold, 0.0, 0.0, 0.0, 1.0, "", "", "",                                                     \
    "pixels whose confidence is below this are invalid (0 keeps every estimate)")                                     \
  X(int, point_cloud_decimation, 1, 1, 1, ranges::kMaxPointCloudDecimation, "", "", "",                               \
    "points2 keeps every n-th row and column (organised, ceil(H/n) x ceil(W/n))")                                     \
  X(double, points_max_rate, 0.0, 0.0, 0.0, ranges::kMaxPointsRate, "Hz", "off", "",                                  \
    "highest rate at which points2 is computed and published; 0 = every frame")                                       \
  X(double, max_latency_ms, 0.0, 0.0, 0.0, ranges::kMaxLatencyMs, "ms", "off", "",                                    \
    "latency budget per frame from the pair's arrival to publication: iterative matchers run as many of the "         \
    "iterations as fit, at least one; 0 = off")

#define MLG_STEREO_DECLARE_SETTING(type, name, cli_default, node_default, lo, hi, unit, zero, flag, help) \
  type name = cli_default;

// The matching settings, at the command line's defaults (node_match_settings() gives the node's).
struct MatchSettings {
  MLG_STEREO_MATCH_SETTINGS(MLG_STEREO_DECLARE_SETTING)
};

struct OutputSettings {
  MLG_STEREO_OUTPUT_SETTINGS(MLG_STEREO_DECLARE_SETTING)
};

enum class SettingType { Int, Double, Bool };

// One row of the table, as data.
struct SettingInfo {
  std::string name;
  SettingType type;
  double cli_default, node_default, min, max;
  std::string unit;
  std::string zero;  // what 0 means where it is not a value ("auto", "off"), else ""
  std::string flag, help;
};

const std::vector<SettingInfo>& match_setting_table();
const std::vector<SettingInfo>& output_setting_table();
// nullptr when neither table has `name`.
const SettingInfo* find_setting(const std::string& name);

// The settings at the node's defaults (the .cfg's and the launch file's).
MatchSettings node_match_settings();
OutputSettings node_output_settings();

// A setting's value by name (bools 0/1); std::invalid_argument naming an unknown setting.
double setting_value(const MatchSettings& s, const std::string& name);
double setting_value(const OutputSettings& s, const std::string& name);
// Sets it (an int or bool from the nearest whole number); std::invalid_argument naming an unknown setting.
void set_setting(MatchSettings& s, const std::string& name, double value);
void set_setting(OutputSettings& s, const std::string& name, double value);

// "iterations=5 max_disparity=256 ...": every matching setting, for keys and report headers.
std::string describe_settings(const MatchSettings& s);
// The value as the table's type writes it: "5", "0.5", "on" / "off".
std::string format_setting(const SettingInfo& info, double value);

}  // namespace mlg_stereo
