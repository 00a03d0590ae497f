#include "mlg_stereo/ros/frame_settings.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace mlg_stereo {
namespace ros1 {
namespace {

bool is_match_setting(const std::string& name) {
  const auto& table = match_setting_table();
  return std::any_of(table.begin(), table.end(), [&](const SettingInfo& row) { return row.name == name; });
}

double clamp_noted(const SettingInfo& row, double value, double lo, std::vector<std::string>* notes) {
  const double clamped = std::min(std::max(value, lo), row.max);
  if (clamped != value && notes) {
    std::ostringstream text;
    text << row.name << " " << value << " is outside [" << lo << ", " << row.max << "]; using " << clamped;
    notes->push_back(text.str());
  }
  return clamped;
}

}  // namespace

double setting_value(const FrameSettings& s, const std::string& name) {
  return is_match_setting(name) ? setting_value(s.match(), name) : setting_value(s.output(), name);
}

void set_setting(FrameSettings& s, const std::string& name, double value) {
  if (is_match_setting(name)) {
    set_setting(static_cast<MatchSettings&>(s), name, value);
  } else {
    set_setting(static_cast<OutputSettings&>(s), name, value);
  }
}

FrameSettings sanitize_settings(const FrameSettings& requested, std::vector<std::string>* notes,
                                const FrameSettings& previous) {
  FrameSettings s = requested;
  for (const auto* table : {&match_setting_table(), &output_setting_table()}) {
    for (const SettingInfo& row : *table) {
      if (row.type == SettingType::Bool) continue;
      double value = setting_value(s, row.name);
      double lo = row.min;
      if (row.name == "input_scale") {
        // 0 asks for the automatic scale; anything else that is not a usable factor is brought into range.
        if (std::isnan(value) || value < 0.0) value = ranges::kMinScale;
        if (value == 0.0) continue;
        lo = ranges::kMinScale;
      } else if (std::isnan(value)) {
        value = row.node_default;
      }
      set_setting(s, row.name, clamp_noted(row, value, lo, notes));
    }
  }
  if (s.min_depth >= s.max_depth) {
    if (notes) {
      std::ostringstream text;
      text << "min_depth " << s.min_depth << " must be below max_depth " << s.max_depth << "; refused, keeping "
           << previous.min_depth << " .. " << previous.max_depth << " m";
      notes->push_back(text.str());
    }
    s.min_depth = previous.min_depth;
    s.max_depth = previous.max_depth;
  }
  return s;
}

}  // namespace ros1
}  // namespace mlg_stereo
