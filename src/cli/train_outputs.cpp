// `mlg_stereo train`'s files in the run folder.
#include "train_outputs.hpp"

#include <ATen/Parallel.h>

#include <filesystem>
#include <stdexcept>
#include <thread>
#include <vector>

#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/model/model_file.hpp"

namespace mlg_stereo::train_cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kCsvHeader =
    "step,loss,loss_initial,loss_iterative,epe,learning_rate,grad_norm,valid_pixels,skipped,step_seconds,"
    "loss_self_supervised,photometric,loss_teacher,teacher_epe,skip_reason";

// Keeps the log's rows for steps before `next_step` (a resumed run rewrites the steps after its checkpoint).
void prepare_log(const std::string& path, int64_t next_step) {
  std::vector<std::string> keep{kCsvHeader};
  std::ifstream in(path);
  std::string line;
  for (bool header = true; std::getline(in, line); header = false) {
    if (header || line.empty()) continue;
    if (std::stoll(line.substr(0, line.find(','))) < next_step) keep.push_back(line);
  }
  in.close();
  std::ofstream out(path, std::ios::trunc);
  for (const auto& l : keep) out << l << '\n';
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace

std::string checkpoint_path(const std::string& output) { return (fs::path(output) / "checkpoint.safetensors").string(); }
std::string model_path(const std::string& output) { return (fs::path(output) / "model.safetensors").string(); }
std::string log_path(const std::string& output) { return (fs::path(output) / "train_log.csv").string(); }

void save_run(Trainer& trainer, const std::string& output) {
  trainer.save_checkpoint(checkpoint_path(output));
  save_model(model_path(output), trainer.model(),
             {{"trained_steps", std::to_string(trainer.next_step())},
              {kMetaTrainedMaxDisparity, std::to_string(static_cast<int64_t>(trainer.options().scene_max_disparity))},
              {"trainer_options", trainer_options_to_json(trainer.options())}});
}

TrainLog::TrainLog(const std::string& output, int64_t next_step) {
  prepare_log(log_path(output), next_step);
  out_.open(log_path(output), std::ios::app);
}

void TrainLog::append(const StepStats& s) {
  out_ << s.step << ',' << s.loss << ',' << s.loss_initial << ',' << s.loss_iterative << ',' << s.epe << ','
       << s.learning_rate << ',' << s.grad_norm << ',' << s.valid_pixels << ',' << int(s.skipped) << ','
       << s.seconds << ',' << s.loss_self_supervised << ',' << s.photometric << ','
       << s.loss_teacher << ',' << s.teacher_epe << ',' << s.skip_reason << '\n'
       << std::flush;
}

void write_summary(const std::string& output, const Trainer& t, const RunTotals& r, const std::string& data) {
  JsonValue j = JsonValue::object();
  j["next_step"] = t.next_step();
  j["total_steps"] = t.options().total_steps;
  j["steps_this_run"] = r.steps;
  j["seconds_this_run"] = r.seconds;
  j["mean_loss_last_steps"] = r.recent > 0 ? r.loss_sum / double(r.recent) : 0.0;
  j["mean_epe_last_steps"] = r.recent > 0 ? r.epe_sum / double(r.recent) : 0.0;
  j["averaged_steps"] = r.recent;
  j["skipped_steps_this_run"] = r.skipped;
  j["consecutive_skipped_at_end"] = r.consecutive_skipped;
  if (!r.stopped_because.empty()) j["stopped_because"] = r.stopped_because;
  j["threads"] = static_cast<int64_t>(at::get_num_threads());
  j["hardware_concurrency"] = static_cast<int64_t>(std::thread::hardware_concurrency());
  j["device"] = t.options().device;
  j["data"] = data;
  save_json_file((fs::path(output) / "summary.json").string(), j);
}

}  // namespace mlg_stereo::train_cli
