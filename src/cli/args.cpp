#include "mlg_stereo/cli/args.hpp"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>

#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/setting_ranges.hpp"
#include "mlg_stereo/common/split_list.hpp"
#ifdef MLG_STEREO_HAVE_OPENCV
#include "mlg_stereo/matchers/sgbm_matcher.hpp"
#endif

namespace mlg_stereo {
namespace cli {

std::string ParsedArgs::value(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  return it == values_.end() || it->second.empty() ? fallback : it->second.back();
}

const std::vector<std::string>& ParsedArgs::values(const std::string& name) const {
  static const std::vector<std::string> none;
  const auto it = values_.find(name);
  return it == values_.end() ? none : it->second;
}

int ParsedArgs::int_value(const std::string& name, int fallback, int lo, int hi) const {
  if (!has(name)) return fallback;
  const std::string text = value(name);
  std::size_t used = 0;
  long v = 0;
  try {
    v = std::stol(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) throw ValueError("--" + name + ": expected an integer, got '" + text + "'");
  if (v < lo || v > hi) {
    throw ValueError("--" + name + " must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + text);
  }
  return static_cast<int>(v);
}

double ParsedArgs::double_value(const std::string& name, double fallback) const {
  if (!has(name)) return fallback;
  const std::string text = value(name);
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(v)) {
    throw ValueError("--" + name + ": expected a number, got '" + text + "'");
  }
  return v;
}

void ParsedArgs::require(const std::vector<std::string>& names) const {
  for (const std::string& n : names) {
    if (!has(n)) throw UsageError("missing required option --" + n);
  }
}

const OptionSpec* ArgParser::find(const std::string& name) const {
  for (const OptionSpec& o : options_) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

ParsedArgs ArgParser::parse(const std::vector<std::string>& args) const {
  ParsedArgs out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string arg = (args[i] == "-h" && find("help")) ? std::string("--help") : args[i];
    if (arg == "--") {
      out.positional.insert(out.positional.end(), args.begin() + static_cast<std::ptrdiff_t>(i) + 1, args.end());
      break;
    }
    if (arg.size() < 3 || arg.compare(0, 2, "--") != 0) {
      if (!arg.empty() && arg[0] == '-' && arg.size() > 1) throw UsageError("unknown option '" + arg + "'");
      out.positional.push_back(arg);
      continue;
    }
    const auto eq = arg.find('=');
    const std::string name = arg.substr(2, eq == std::string::npos ? std::string::npos : eq - 2);
    const OptionSpec* spec = find(name);
    if (!spec) throw UsageError("unknown option '--" + name + "'");
    if (out.has(name) && !spec->repeatable) throw UsageError("option --" + name + " given more than once");
    std::vector<std::string>& slot = out.values_[name];
    if (spec->is_flag()) {
      if (eq != std::string::npos) throw UsageError("option --" + name + " takes no value");
      continue;
    }
    if (eq != std::string::npos) {
      slot.push_back(arg.substr(eq + 1));
    } else if (i + 1 < args.size() && args[i + 1].compare(0, 2, "--") != 0) {
      slot.push_back(args[++i]);  // a single leading '-' is a value (negative numbers)
    } else {
      throw UsageError("option --" + name + " needs a value (" + spec->metavar + ")");
    }
  }
  return out;
}

std::string ArgParser::help() const {
  std::ostringstream s;
  for (const OptionSpec& o : options_) {
    std::string head = "  --" + o.name + (o.is_flag() ? "" : " " + o.metavar);
    if (head.size() < 26) head.resize(26, ' ');
    else head += "  ";
    s << head << o.help << '\n';
  }
  return s.str();
}

std::string device_value(const ParsedArgs& a) {
  const std::string d = a.value("device", "cpu");
  if (!is_device_name(d)) throw ValueError("--device: unknown value '" + d + "' (allowed: " + device_names_text() + ")");
  return d;
}

std::string precision_value_of(const std::string& p, const std::string& device) {
  const auto& names = precision_names();
  if (std::find(names.begin(), names.end(), p) == names.end()) {
    throw ValueError("--precision: unknown value '" + p + "' (allowed: " + precision_names_text() + ")");
  }
  if (p == "bf16" && device == "cpu" && !cpu_runs_bf16()) {
    throw ValueError("--precision bf16 needs --device cuda or a CPU with AVX512-BF16 (this one runs fp32)");
  }
  if (p == "fp16" && device == "cpu") throw ValueError("--precision fp16 needs --device cuda (the CPU runs fp32)");
  return p;
}

std::string precision_value(const ParsedArgs& a, const std::string& device) {
  return precision_value_of(a.value("precision", "auto"), device);
}

OptionSpec precision_option() {
  return {"precision", "P",
          "auto (default: mlg's feature network in bf16 on CPUs with AVX512-BF16, fp32 elsewhere) | fp32 | fp16 | bf16"};
}

namespace {

double default_of(const SettingInfo& row, SettingDefaults defaults) {
  return defaults == SettingDefaults::Node ? row.node_default : row.cli_default;
}

bool contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::string range_of(const SettingInfo& row) {
  if (row.name == "input_scale") return "auto or " + format_setting(row, ranges::kMinScale) + ".." + format_setting(row, row.max);
  return format_setting(row, row.min) + ".." + format_setting(row, row.max) + (row.unit.empty() ? "" : " " + row.unit);
}

std::string metavar_of(const SettingInfo& row) {
  if (row.type == SettingType::Int) return "N";
  return row.unit.empty() ? "X" : "V";
}

}  // namespace

std::string setting_option_name(const SettingInfo& row, SettingDefaults defaults) {
  if (row.type != SettingType::Bool) return row.flag;
  return default_of(row, defaults) != 0.0 ? "no-" + row.flag : row.flag;
}

std::vector<OptionSpec> frame_setting_options(SettingDefaults defaults, const std::vector<std::string>& repeatable,
                                              const std::vector<std::string>& omit) {
  std::vector<OptionSpec> options;
  for (const SettingInfo& row : match_setting_table()) {
    const std::string name = setting_option_name(row, defaults);
    if (row.flag.empty() || contains(omit, name)) continue;
    const double d = default_of(row, defaults);
    if (row.type == SettingType::Bool) {
      options.push_back({name, "", (d != 0.0 ? "leave out: " : "switch on: ") + row.help + " (default " +
                                       format_setting(row, d) + ")"});
      continue;
    }
    const std::string shown = row.name == "input_scale" && d == 0.0 ? "auto" : format_setting(row, d);
    options.push_back({name, metavar_of(row), row.help + ", " + range_of(row) + " (default " + shown + ")",
                       contains(repeatable, name)});
  }
  return options;
}

MatchSettings frame_setting_values(const ParsedArgs& a, SettingDefaults defaults,
                                   const std::vector<std::string>& omit) {
  MatchSettings s = defaults == SettingDefaults::Node ? node_match_settings() : MatchSettings();
  for (const SettingInfo& row : match_setting_table()) {
    const std::string name = setting_option_name(row, defaults);
    if (row.flag.empty() || !a.has(name) || contains(omit, name)) continue;
    if (row.type == SettingType::Bool) {
      set_setting(s, row.name, default_of(row, defaults) != 0.0 ? 0.0 : 1.0);
      continue;
    }
    const std::string text = a.value(name);
    double v = 0;
    if (row.name == "input_scale" && text == "auto") {
      v = 0.0;
    } else if (row.type == SettingType::Int) {
      v = a.int_value(name, 0, static_cast<int>(row.min), static_cast<int>(row.max));
    } else {
      v = a.double_value(name, 0.0);
      const double lo = row.name == "input_scale" ? ranges::kMinScale : row.min;
      if (!(v >= lo && v <= row.max)) {
        throw ValueError("--" + name + " must be in " + range_of(row) + ", got " + text);
      }
    }
    set_setting(s, row.name, v);
  }
  return s;
}

std::vector<std::string> list_value(const ParsedArgs& a, const std::string& option, const std::string& fallback,
                                    const std::vector<std::string>& allowed, const std::string& allowed_text) {
  const auto items = split_list(a.value(option, fallback), ',');
  if (items.empty()) throw ValueError("--" + option + ": none named (allowed: " + allowed_text + ")");
  for (const auto& item : items) {
    if (std::find(allowed.begin(), allowed.end(), item) == allowed.end()) {
      throw ValueError("--" + option + ": unknown value '" + item + "' (allowed: " + allowed_text + ")");
    }
  }
  return items;
}

std::string range_text(int lo, int hi) { return std::to_string(lo) + ".." + std::to_string(hi); }

int network_disparity_value(const ParsedArgs& a, const std::string& option, int fallback) {
  const int d = a.int_value(option, fallback, ranges::kMinNetworkDisparity, ranges::kMaxNetworkDisparity);
  if (d % ranges::kNetworkDisparityStep != 0) {
    throw ValueError("--" + option + " must be a multiple of " + std::to_string(ranges::kNetworkDisparityStep) +
                     ", got " + a.value(option));
  }
  return d;
}

std::string network_disparity_help() {
  return "multiple of " + std::to_string(ranges::kNetworkDisparityStep) + " in " +
         range_text(ranges::kMinNetworkDisparity, ranges::kMaxNetworkDisparity);
}

std::pair<int64_t, int64_t> parse_size(const std::string& option, const std::string& value, int64_t lo, int64_t hi) {
  const auto x = value.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument(value);
    size_t w_end = 0, h_end = 0;
    const std::string ws = value.substr(0, x), hs = value.substr(x + 1);
    const auto w = std::stoll(ws, &w_end), h = std::stoll(hs, &h_end);
    if (w_end != ws.size() || h_end != hs.size()) throw std::invalid_argument(value);  // "640x480px"
    if (w < lo || h < lo || w > hi || h > hi) throw std::out_of_range(value);
    return {w, h};
  } catch (const std::logic_error&) {
    throw ValueError("--" + option + ": expected WxH with W and H in " + std::to_string(lo) + ".." +
                     std::to_string(hi) + ", got '" + value + "'");
  }
}

int run_command(const std::string& name, const ArgParser& parser, const std::string& usage, int argc, char** argv,
                const std::function<int(const ParsedArgs&)>& body) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  try {
    const ParsedArgs parsed = parser.parse(args);
    if (parsed.flag("help")) {
      std::cout << usage;
      return 0;
    }
    return body(parsed);
  } catch (const UsageError& e) {
    std::cerr << name << ": " << e.what() << "\n\n" << usage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << name << ": error: " << e.what() << "\n";
    return 1;
  }
}

#ifdef MLG_STEREO_HAVE_OPENCV
namespace {

std::string preset_value(const ParsedArgs& a, const std::string& option, const std::string& fallback) {
  const auto names = list_value(a, option, fallback, sgbm_preset_names(), sgbm_preset_names_text());
  if (names.size() != 1) throw ValueError("--" + option + ": one preset, got '" + a.value(option) + "'");
  return names.front();
}

}  // namespace

OptionSpec sgbm_preset_option() {
  return {"sgbm-preset", "NAME",
          "the sgbm backend's parameters: " + sgbm_preset_names_text() + " (default " + kDefaultSgbmPreset +
              ", stereo_image_proc's; opencv: OpenCV's recommended settings, block 5, 3-way)"};
}

std::string sgbm_preset_value(const ParsedArgs& a) { return preset_value(a, "sgbm-preset", kDefaultSgbmPreset); }

OptionSpec fusion_sgbm_preset_option() {
  return {"fusion-sgbm-preset", "NAME",
          "the SGBM fusion's parameters (mlg, torchscript): " + sgbm_preset_names_text() + " (default " +
              MatcherSpec().fusion_sgbm_preset + ")"};
}

std::string fusion_sgbm_preset_value(const ParsedArgs& a) {
  return preset_value(a, "fusion-sgbm-preset", MatcherSpec().fusion_sgbm_preset);
}

StereoDatasetKind dataset_kind_value(const ParsedArgs& a, const std::string& fallback) {
  try {
    return parse_stereo_dataset_kind(a.value("dataset", fallback));
  } catch (const std::invalid_argument& e) {
    throw ValueError(std::string("--dataset: ") + e.what());
  }
}
#endif

}  // namespace cli
}  // namespace mlg_stereo
