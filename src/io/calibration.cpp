#include "mlg_stereo/io/calibration.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace mlg_stereo {
namespace {

using KeyValues = std::map<std::string, std::string>;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Splits "key<sep>value" lines; lines without the separator are ignored (comments, blank lines).
KeyValues split_lines(const std::string& text, char sep) {
  KeyValues kv;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto pos = line.find(sep);
    if (pos == std::string::npos) continue;
    const std::string key = trim(line.substr(0, pos));
    if (!key.empty()) kv[key] = trim(line.substr(pos + 1));
  }
  return kv;
}

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::runtime_error("calibration " + source + ": " + what);
}

const std::string& require(const KeyValues& kv, const std::string& key, const std::string& source) {
  const auto it = kv.find(key);
  if (it == kv.end()) fail(source, "missing key '" + key + "'");
  return it->second;
}

// Whitespace-separated numbers; brackets and semicolons (Middlebury matrices) count as separators.
std::vector<double> parse_numbers(std::string text, const std::string& key, const std::string& source) {
  for (char& c : text) {
    if (c == '[' || c == ']' || c == ';' || c == ',') c = ' ';
  }
  std::istringstream in(text);
  std::vector<double> values;
  std::string tok;
  while (in >> tok) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(tok, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != tok.size() || !std::isfinite(v)) fail(source, "cannot parse '" + tok + "' in key '" + key + "'");
    values.push_back(v);
  }
  return values;
}

std::vector<double> require_numbers(const KeyValues& kv, const std::string& key, std::size_t count,
                                    const std::string& source) {
  const std::vector<double> v = parse_numbers(require(kv, key, source), key, source);
  if (v.size() != count) {
    fail(source, "key '" + key + "' has " + std::to_string(v.size()) + " numbers, expected " + std::to_string(count));
  }
  return v;
}

StereoCalibration validated(const StereoCalibration& calib, const std::string& source) {
  try {
    calib.validate();
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
  return calib;
}

StereoCalibration from_projections(const KeyValues& kv, const std::string& left, const std::string& right,
                                   const std::string& source) {
  const std::vector<double> pl = require_numbers(kv, left, 12, source);
  const std::vector<double> pr = require_numbers(kv, right, 12, source);
  if (pl[0] <= 0 || pr[0] <= 0) fail(source, "non-positive focal length in '" + left + "' or '" + right + "'");
  StereoCalibration c;
  c.fx = pl[0];
  c.cx_left = pl[2];
  c.fy = pl[5];
  c.cy = pl[6];
  c.cx_right = pr[2];
  // P_i[0][3] = fx * t_i: the camera's x translation in the rectified frame, scaled by fx.
  c.baseline_m = pl[3] / pl[0] - pr[3] / pr[0];
  if (!(c.baseline_m > 0)) {
    fail(source, "baseline from '" + left + "'/'" + right + "' is " + std::to_string(c.baseline_m) +
                     " m; expected the right camera to the right of the left one");
  }
  return validated(c, source);
}

bool is_middlebury(const std::string& text) {
  const KeyValues kv = split_lines(text, '=');
  return kv.count("cam0") != 0 || kv.count("cam1") != 0;
}

std::string read_text(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw std::runtime_error("calibration file not found: " + path);
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw std::runtime_error("calibration path is not a regular file: " + path);
  }
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read calibration file: " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

StereoCalibration parse_middlebury_calibration(const std::string& text, const std::string& source) {
  const KeyValues kv = split_lines(text, '=');
  const std::vector<double> k0 = require_numbers(kv, "cam0", 9, source);
  const std::vector<double> k1 = require_numbers(kv, "cam1", 9, source);
  const double baseline_mm = require_numbers(kv, "baseline", 1, source)[0];
  StereoCalibration c;
  c.fx = k0[0];
  c.fy = k0[4];
  c.cx_left = k0[2];
  c.cy = k0[5];
  c.cx_right = k1[2];
  c.baseline_m = baseline_mm / 1000.0;
  if (kv.count("doffs")) {
    // Middlebury defines doffs = cx1 - cx0; a file where they disagree is corrupt or hand-edited.
    const double doffs = require_numbers(kv, "doffs", 1, source)[0];
    if (std::abs(doffs - (c.cx_right - c.cx_left)) > 0.05) {
      fail(source, "key 'doffs' (" + std::to_string(doffs) + ") differs from cam1 cx - cam0 cx (" +
                       std::to_string(c.cx_right - c.cx_left) + ")");
    }
  }
  return validated(c, source);
}

StereoCalibration parse_kitti_calibration(const std::string& text, const std::string& source) {
  const KeyValues kv = split_lines(text, ':');
  // Karlsruhe: *_roi matrices belong to the cropped images that the sequences ship.
  if (kv.count("P1_roi") && kv.count("P2_roi")) return from_projections(kv, "P1_roi", "P2_roi", source);
  if (kv.count("P_rect_02") || kv.count("P_rect_03")) return from_projections(kv, "P_rect_02", "P_rect_03", source);
  if (kv.count("P2") && kv.count("P3")) return from_projections(kv, "P2", "P3", source);
  if (kv.count("P1") && kv.count("P2")) return from_projections(kv, "P1", "P2", source);
  fail(source, "no rectified projection pair found (expected P1_roi/P2_roi, P_rect_02/P_rect_03, P2/P3 or P1/P2)");
}

StereoCalibration load_calibration(const std::string& path) {
  const std::string text = read_text(path);
  if (is_middlebury(text)) return parse_middlebury_calibration(text, path);
  const KeyValues kv = split_lines(text, ':');
  for (const char* key : {"P1_roi", "P_rect_02", "P_rect_03", "P2", "P3", "P1"}) {
    if (kv.count(key)) return parse_kitti_calibration(text, path);
  }
  fail(path, "unrecognised format: expected a Middlebury calib.txt (cam0=, cam1=, baseline=) or KITTI/Karlsruhe "
             "projection matrices (P2:/P3:, P_rect_02:/P_rect_03:, P1_roi:/P2_roi:)");
}

}  // namespace mlg_stereo
