// `mlg_stereo info`: what a configuration or model file holds, per paper module, for people and scripts.
#include <cmath>
#include <iomanip>
#include <iostream>

#include "mlg_stereo/cli/args.hpp"
#include "mlg_stereo/cli/commands.hpp"
#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/network/ops/operator_check.hpp"

namespace mlg_stereo {
namespace {

const std::vector<cli::OptionSpec>& info_options() {
  static const std::vector<cli::OptionSpec> options = {
      {"config", "NAME", "a shipped configuration: tiny, vits, vitb, vitl, vitg"},
      {"model", "FILE", "a model file (.safetensors written by mlg_stereo)"},
      {"json", "", "print JSON: {\"config\", \"modules\", \"total_parameters\", \"operators\"}"},
      {"help", "", "show this help"},
  };
  return options;
}

// What --precision auto runs on this CPU, and why.
std::string cpu_precision_text() {
  if (cpu_runs_bf16()) return "bf16 feature network (AVX512-BF16, oneDNN), fp32 elsewhere";
  return std::string("fp32 (") + (cpu_has_avx512_bf16() ? "AVX512-BF16 but no oneDNN in this libtorch" : "no AVX512-BF16") + ")";
}

// The operator check's findings (operator_check.hpp), each with the route the network takes.
void print_operators(const OperatorReport& report) {
  std::cout << "libtorch operators on this CPU: " << report.summary() << "\n";
  for (const auto& f : report.findings) {
    std::cout << "  " << std::left << std::setw(34) << f.name << std::right << std::scientific << std::setprecision(1)
              << f.relative_error << (f.right ? "  right" : "  WRONG") << ", runs " << f.route;
    if (!f.right) std::cout << " (" << f.route_error << ")";
    std::cout << "\n" << std::defaultfloat;
  }
}

JsonValue operators_json(const OperatorReport& report) {
  JsonValue list = JsonValue::array();
  for (const auto& f : report.findings) {
    JsonValue o = JsonValue::object();
    o["name"] = f.name;
    auto number = [](double v) { return std::isfinite(v) ? JsonValue(v) : JsonValue("non-finite"); };
    o["relative_error"] = number(f.relative_error);
    o["right"] = f.right;
    o["route"] = f.route;
    o["route_error"] = number(f.route_error);
    list.push_back(o);
  }
  return list;
}

int64_t refinement_parameters(const FullResolutionRefinement& refinement) {
  int64_t n = 0;
  for (const auto& p : refinement->parameters()) n += p.numel();
  return n;
}

void print_table(const std::string& name, const std::map<std::string, int64_t>& counts, const std::string& torch_version) {
  std::cout << "configuration: " << name << "\n" << "libtorch: " << torch_version
            << (torch::cuda::is_available() ? ", CUDA devices: " + std::to_string(torch::cuda::device_count()) : ", no CUDA")
            << "\n" << "CPU precision auto: " << cpu_precision_text() << "\n";
  print_operators(operator_report());
  std::cout << "\nparameters per module:\n";
  for (const auto& [module, n] : counts) {
    if (module == "total") continue;
    std::cout << "  " << std::left << std::setw(10) << module << std::right << std::setw(14) << n << "  ("
              << std::fixed << std::setprecision(2) << n / 1e6 << " M)\n";
  }
  std::cout << "  " << std::left << std::setw(10) << "total" << std::right << std::setw(14) << counts.at("total")
            << "  (" << std::fixed << std::setprecision(2) << counts.at("total") / 1e6 << " M)\n";
}

}  // namespace

int run_info_command(int argc, char** argv) {
  cli::ArgParser parser(info_options());
  cli::ParsedArgs args;
  try {
    args = parser.parse(std::vector<std::string>(argv + 1, argv + argc));
    if (args.flag("help")) {
      std::cout << "usage: mlg_stereo info (--config NAME | --model FILE) [--json]\n" << parser.help();
      return 0;
    }
    if (args.has("config") == args.has("model")) throw cli::UsageError("info: give exactly one of --config or --model");
  } catch (const cli::UsageError& e) {
    std::cerr << e.what() << "\nusage: mlg_stereo info (--config NAME | --model FILE) [--json]\n";
    return 2;
  }
  try {
    MlgStereo model{nullptr};
    FullResolutionRefinement refinement{nullptr};
    if (args.has("model")) {
      auto loaded = load_model(args.value("model"));
      model = loaded.model;
      refinement = loaded.refinement;
    } else {
      torch::NoGradGuard no_grad;
      model = create_model(load_builtin_config(args.value("config")));
    }
    const auto counts = parameter_breakdown(model);
    const std::string name = model->config().name;
    if (args.flag("json")) {
      JsonValue modules = JsonValue::object();
      for (const auto& [module, n] : counts) {
        if (module != "total") modules[module] = n;
      }
      JsonValue j = JsonValue::object();
      j["config"] = name;
      j["modules"] = modules;
      j["total_parameters"] = counts.at("total");
      j["learned_refinement"] = refinement ? parse_json(refinement_options_to_json(refinement->options())) : JsonValue();
      j["learned_refinement_parameters"] = refinement ? refinement_parameters(refinement) : 0;
      j["operators"] = operators_json(operator_report());
      j["cpu_precision_auto"] = cpu_precision_text();
      std::cout << dump_json(j, 2) << "\n";
    } else {
      print_table(name, counts, TORCH_VERSION);
      if (refinement) {
        const auto& o = refinement->options();
        std::cout << "learned full-resolution refinement: " << refinement_parameters(refinement) << " parameters ("
                  << o.channels << " channels, fold " << o.fold << ", offsets +-" << o.max_offset << " px, residual"
                  << " at most " << o.max_residual << " px)\n";
      } else {
        std::cout << "learned full-resolution refinement: none in this file\n";
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "info: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace mlg_stereo
