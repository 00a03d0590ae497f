#include "mlg_stereo/common/frame_settings_table.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace mlg_stereo {
namespace {

template <typename T>
constexpr SettingType type_of();
template <>
constexpr SettingType type_of<int>() { return SettingType::Int; }
template <>
constexpr SettingType type_of<double>() { return SettingType::Double; }
template <>
constexpr SettingType type_of<bool>() { return SettingType::Bool; }

#define MLG_STEREO_SETTING_ROW(type, name, cli_default, node_default, lo, hi, unit, zero, flag, help) \
  SettingInfo{#name, type_of<type>(), static_cast<double>(cli_default), static_cast<double>(node_default), \
              static_cast<double>(lo), static_cast<double>(hi), unit, zero, flag, help},

template <typename T>
T from_double(double v) {
  if constexpr (std::is_same_v<T, double>) return v;
  else if constexpr (std::is_same_v<T, bool>) return v != 0.0;
  else return static_cast<T>(std::lround(v));
}

[[noreturn]] void unknown(const std::string& name) {
  throw std::invalid_argument("unknown frame setting '" + name + "'");
}

}  // namespace

const std::vector<SettingInfo>& match_setting_table() {
  static const std::vector<SettingInfo> table{MLG_STEREO_MATCH_SETTINGS(MLG_STEREO_SETTING_ROW)};
  return table;
}

const std::vector<SettingInfo>& output_setting_table() {
  static const std::vector<SettingInfo> table{MLG_STEREO_OUTPUT_SETTINGS(MLG_STEREO_SETTING_ROW)};
  return table;
}

const SettingInfo* find_setting(const std::string& name) {
  for (const auto* table : {&match_setting_table(), &output_setting_table()}) {
    for (const auto& row : *table) {
      if (row.name == name) return &row;
    }
  }
  return nullptr;
}

#define MLG_STEREO_NODE_DEFAULT(type, name, cli_default, node_default, lo, hi, unit, zero, flag, help) \
  s.name = node_default;

MatchSettings node_match_settings() {
  MatchSettings s;
  MLG_STEREO_MATCH_SETTINGS(MLG_STEREO_NODE_DEFAULT)
  return s;
}

OutputSettings node_output_settings() {
  OutputSettings s;
  MLG_STEREO_OUTPUT_SETTINGS(MLG_STEREO_NODE_DEFAULT)
  return s;
}

#define MLG_STEREO_GET_SETTING(type, field, cli_default, node_default, lo, hi, unit, zero, flag, help) \
  if (name == #field) return static_cast<double>(s.field);
#define MLG_STEREO_SET_SETTING(type, field, cli_default, node_default, lo, hi, unit, zero, flag, help) \
  if (name == #field) {                                                                           \
    s.field = from_double<type>(value);                                                           \
    return;                                                                                       \
  }

double setting_value(const MatchSettings& s, const std::string& name) {
  MLG_STEREO_MATCH_SETTINGS(MLG_STEREO_GET_SETTING)
  unknown(name);
}

double setting_value(const OutputSettings& s, const std::string& name) {
  MLG_STEREO_OUTPUT_SETTINGS(MLG_STEREO_GET_SETTING)
  unknown(name);
}

void set_setting(MatchSettings& s, const std::string& name, double value) {
  MLG_STEREO_MATCH_SETTINGS(MLG_STEREO_SET_SETTING)
  unknown(name);
}

void set_setting(OutputSettings& s, const std::string& name, double value) {
  MLG_STEREO_OUTPUT_SETTINGS(MLG_STEREO_SET_SETTING)
  unknown(name);
}

std::string format_setting(const SettingInfo& info, double value) {
  if (info.type == SettingType::Bool) return value != 0.0 ? "on" : "off";
  char text[32];
  std::snprintf(text, sizeof(text), info.type == SettingType::Int ? "%.0f" : "%g", value);
  return text;
}

std::string describe_settings(const MatchSettings& s) {
  std::string text;
  for (const auto& row : match_setting_table()) {
    text += (text.empty() ? "" : " ") + row.name + "=" + format_setting(row, setting_value(s, row.name));
  }
  return text;
}

}  // namespace mlg_stereo
