// A small command-line option parser: "--key value", "--key=value", repeatable keys, flags, and errors that
// name the option. Value checks (ranges, numbers) are separate from parsing so that a command can tell
// usage errors (exit 2) from bad values (exit 1).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "mlg_stereo/common/frame_settings_table.hpp"

#ifdef MLG_STEREO_HAVE_OPENCV
#include "mlg_stereo/io/stereo_datasets.hpp"
#endif

namespace mlg_stereo {
namespace cli {

// Malformed command line: unknown option, missing value, repeated option, missing required option.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A well-formed option whose value is unacceptable (not a number, out of range).
struct ValueError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;          // without the leading "--"
  std::string metavar;       // empty for flags
  std::string help;
  bool repeatable = false;   // may be given more than once (values accumulate)

  bool is_flag() const { return metavar.empty(); }
};

class ParsedArgs {
 public:
  bool has(const std::string& name) const { return values_.count(name) != 0; }
  bool flag(const std::string& name) const { return has(name); }
  // The last value given, or `fallback` when the option is absent.
  std::string value(const std::string& name, const std::string& fallback = "") const;
  const std::vector<std::string>& values(const std::string& name) const;
  // Throw ValueError naming "--name" when the value is not a number or lies outside [lo, hi].
  int int_value(const std::string& name, int fallback, int lo, int hi) const;
  double double_value(const std::string& name, double fallback) const;
  // Throws UsageError naming the first of `names` that is absent.
  void require(const std::vector<std::string>& names) const;

  std::vector<std::string> positional;

 private:
  friend class ArgParser;
  std::map<std::string, std::vector<std::string>> values_;
};

class ArgParser {
 public:
  explicit ArgParser(std::vector<OptionSpec> options) : options_(std::move(options)) {}
  // Parses args (the program and command names already removed). "--" ends the options. Throws UsageError.
  ParsedArgs parse(const std::vector<std::string>& args) const;
  // One line per option: "  --name METAVAR  help".
  std::string help() const;

 private:
  const OptionSpec* find(const std::string& name) const;
  std::vector<OptionSpec> options_;
};

// The compute options every command takes, checked alike (names from common/compute_options.hpp):
// --device (default cpu), --precision (default fp32; fp16/bf16 only with a CUDA device). ValueError names
// the option and lists what it accepts. `value` is one of several --precision values (bench).
std::string device_value(const ParsedArgs& args);
std::string precision_value(const ParsedArgs& args, const std::string& device);
std::string precision_value_of(const std::string& value, const std::string& device);

// --precision P, with the text every command shows.
OptionSpec precision_option();
#ifdef MLG_STEREO_HAVE_OPENCV
// --sgbm-preset NAME: the SGBM parameters of the sgbm backend and of the fusion (matchers/sgbm_matcher.hpp).
// Only where the build has OpenCV (SGBM).
OptionSpec sgbm_preset_option();
// Its value, "stereo_image_proc" when absent; ValueError naming --sgbm-preset and the presets otherwise.
std::string sgbm_preset_value(const ParsedArgs& args);
// --fusion-sgbm-preset NAME: the SGBM fusion's (default opencv), checked alike.
OptionSpec fusion_sgbm_preset_option();
std::string fusion_sgbm_preset_value(const ParsedArgs& args);
#endif

// The per-frame settings' options (common/frame_settings_table.hpp), one per matching setting with a flag, with
// the defaults of the command line (infer, eval, bench) or of the node (stream plays a live camera). A bool's
// option turns it the other way from that default ("--no-sgbm-fusion", "--warm-start"); --scale takes "auto"
// for 0. Names in `repeatable` may be given more than once (bench's --iters); names in `omit` are left out.
enum class SettingDefaults { CommandLine, Node };
std::vector<OptionSpec> frame_setting_options(SettingDefaults defaults,
                                              const std::vector<std::string>& repeatable = {},
                                              const std::vector<std::string>& omit = {});
// The values given (the last one of a repeatable option), the defaults elsewhere; ValueError naming the option
// and its range when a value is not a number or lies outside the table's range.
// `omit`: as frame_setting_options' (a command's own option of that name is left to it).
MatchSettings frame_setting_values(const ParsedArgs& args, SettingDefaults defaults,
                                   const std::vector<std::string>& omit = {});
// The option's name of a table setting ("iters" for iterations; "no-sgbm-fusion" for a bool that is on).
std::string setting_option_name(const SettingInfo& row, SettingDefaults defaults);

// A comma-separated --option (fallback when absent) whose every item is one of `allowed`; ValueError naming
// --option and the unknown item (or that none was named), listing allowed_text.
std::vector<std::string> list_value(const ParsedArgs& args, const std::string& option, const std::string& fallback,
                                    const std::vector<std::string>& allowed, const std::string& allowed_text);

// "LO..HI", as help strings and messages write a range (of common/setting_ranges.hpp).
std::string range_text(int lo, int hi);

// A --option giving the network's disparity range (train, bench): a multiple of ranges::kNetworkDisparityStep
// within its bounds, or `fallback` when absent; ValueError naming --option otherwise.
int network_disparity_value(const ParsedArgs& args, const std::string& option, int fallback);
// What such an option's help says of its values: "multiple of 32 in 32..768".
std::string network_disparity_help();

// "WxH" -> (W, H); throws ValueError naming --option unless both lie in [lo, hi].
std::pair<int64_t, int64_t> parse_size(const std::string& option, const std::string& value, int64_t lo, int64_t hi);

#ifdef MLG_STEREO_HAVE_OPENCV
// --dataset KIND (eval, stream, infer --sequence), `fallback` when absent; ValueError naming --dataset and
// listing the kinds otherwise. Only where the build has OpenCV (the commands that read datasets).
StereoDatasetKind dataset_kind_value(const ParsedArgs& args, const std::string& fallback);
#endif

// The entry every subcommand shares: parse args (argv[0] is the command name), answer --help, run body.
// UsageError: "NAME: message", the usage, exit 2. Any other exception: "NAME: error: message", exit 1.
int run_command(const std::string& name, const ArgParser& parser, const std::string& usage, int argc, char** argv,
                const std::function<int(const ParsedArgs&)>& body);

}  // namespace cli
}  // namespace mlg_stereo
