// The ranges of the per-frame settings, one definition for the command line, the node and the network: the
// settings table (common/frame_settings_table.hpp) takes its rows' ranges from here, cfg/StereoDepth.cfg
// repeats them for dynamic_reconfigure and a ROS unit test compares the generated config with the table.
#pragma once

namespace mlg_stereo::ranges {

constexpr int kMinIterations = 1, kMaxIterations = 64;
// The network's own disparity range (RunSettings::max_disparity; train and bench --max-disp): a multiple of
// kNetworkDisparityStep within these bounds.
constexpr int kNetworkDisparityStep = 32, kMinNetworkDisparity = 32, kMaxNetworkDisparity = 768;
// Half-width (matched px) of the band the mlg backend's estimate is refined in; 0 switches refinement off.
constexpr int kMaxRefinementRadius = 16, kDefaultRefinementRadius = 6;
// Search range in input-image pixels (node max_disparity, infer/eval --max-disp).
constexpr int kMinDisparityRange = 16, kMaxDisparityRange = 3072;
constexpr double kMinScale = 0.1, kMaxScale = 1.0;  // explicit matching scale; 0 means automatic
constexpr double kMaxMinDepth = 1e4, kMinMaxDepth = 0.01, kMaxMaxDepth = 1e4;  // metres
constexpr int kMaxPointCloudDecimation = 16;
constexpr double kMaxPointsRate = 100.0;   // Hz
constexpr double kMaxLatencyMs = 60000.0;
constexpr double kMaxConvergencePx = 10.0;  // stream: mean update below which the iterations stop

}  // namespace mlg_stereo::ranges
