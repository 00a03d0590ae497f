// Entry points of the `mlg_stereo <command>` subcommands. Each receives the arguments after the program name:
// argv[0] is the command name, options follow. Each returns the process exit code: 0 success, 1 failure
// (missing file, bad value), 2 usage error.
#pragma once

namespace mlg_stereo {

int run_infer_command(int argc, char** argv);  // needs OpenCV (src/cli/infer_command.cpp)
int run_info_command(int argc, char** argv);
int run_train_command(int argc, char** argv);
int run_eval_command(int argc, char** argv);   // needs OpenCV
int run_bench_command(int argc, char** argv);
int run_scenes_command(int argc, char** argv);  // needs OpenCV
int run_stream_command(int argc, char** argv);  // needs OpenCV
int run_train_refinement_command(int argc, char** argv);  // needs OpenCV

}  // namespace mlg_stereo
