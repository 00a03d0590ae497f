// The settings one frame is computed with: the table's matching and output settings
// (common/frame_settings_table.hpp) at the node's defaults. The worker copies them once per frame from the
// dynamic reconfigure state, so a change never splits a frame into old and new halves. ROS-free.
#pragma once

#include <string>
#include <vector>

#include "mlg_stereo/common/frame_settings_table.hpp"

namespace mlg_stereo {
namespace ros1 {

struct FrameSettings : MatchSettings, OutputSettings {
  FrameSettings() : MatchSettings(node_match_settings()), OutputSettings(node_output_settings()) {}
  const MatchSettings& match() const { return *this; }
  const OutputSettings& output() const { return *this; }
};

// Every table setting's value by name (matching and output alike); std::invalid_argument for an unknown name.
double setting_value(const FrameSettings& s, const std::string& name);
void set_setting(FrameSettings& s, const std::string& name, double value);

// `requested` brought into the table's ranges; every value changed is described in *notes (for the log and
// diagnostics). input_scale 0 means automatic, other values are clamped to [0.1, 1]. A depth window that
// cannot work (min_depth >= max_depth) is refused as a whole: the previous window stays.
FrameSettings sanitize_settings(const FrameSettings& requested, std::vector<std::string>* notes,
                                const FrameSettings& previous = FrameSettings());

}  // namespace ros1
}  // namespace mlg_stereo
