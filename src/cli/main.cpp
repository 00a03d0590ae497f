// `mlg_stereo <command> [options]`: dispatches to the subcommands declared in commands.hpp.
#include <iostream>
#include <string>

#include "mlg_stereo/cli/commands.hpp"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

// Commands built into this binary. infer and eval need OpenCV, which CMake may leave out.
const Command kCommands[] = {
#ifdef MLG_STEREO_HAVE_OPENCV
    {"infer", mlg_stereo::run_infer_command, "disparity, depth and point cloud for one stereo pair"},
    {"eval", mlg_stereo::run_eval_command, "metrics of one or more backends on a dataset with ground truth"},
    {"scenes", mlg_stereo::run_scenes_command, "write generated scenes with ground truth (MiddEval3 layout)"},
    {"stream", mlg_stereo::run_stream_command, "play a sequence as a live camera: rate, latency, accuracy per frame"},
    {"train-refinement", mlg_stereo::run_train_refinement_command,
     "train a model file's learned full-resolution refinement on its own outputs"},
#endif
    {"info", mlg_stereo::run_info_command, "describe a model file, the build and the devices"},
    {"bench", mlg_stereo::run_bench_command, "time each network stage against SGBM, with peak memory"},
    {"train", mlg_stereo::run_train_command, "train a model on generated scenes and dataset folders"},
};

void print_usage(std::ostream& out) {
  out << "usage: mlg_stereo <command> [options]\n\ncommands:\n";
  for (const Command& c : kCommands) {
    std::string name = c.name;
    name.resize(18, ' ');
    out << "  " << name << c.summary << '\n';
  }
  out << "\n'mlg_stereo <command> --help' describes a command's options.\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    print_usage(std::cerr);
    return 2;
  }
  const std::string command = argv[1];
  if (command == "--help" || command == "-h" || command == "help") {
    print_usage(std::cout);
    return 0;
  }
  for (const Command& c : kCommands) {
    if (command == c.name) return c.run(argc - 1, argv + 1);
  }
  std::cerr << "mlg_stereo: unknown command '" << command << "'\n\n";
  print_usage(std::cerr);
  return 2;
}
