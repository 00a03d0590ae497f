// `mlg_stereo train`'s loop: signals, progress, periodic checkpoints, the final line.
#include "train_loop.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <deque>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <utility>

#include "train_outputs.hpp"

namespace mlg_stereo::train_cli {
namespace {

using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }

std::string duration(double seconds) {
  const auto s = static_cast<int64_t>(seconds);
  std::ostringstream o;
  if (s >= 3600) o << s / 3600 << "h" << std::setw(2) << std::setfill('0') << (s % 3600) / 60 << "m";
  else o << s / 60 << "m" << std::setw(2) << std::setfill('0') << s % 60 << "s";
  return o.str();
}

struct Progress {
  bool tty = isatty(STDERR_FILENO) != 0;
  double smoothed_loss = -1, smoothed_epe = -1, smoothed_seconds = -1;

  void update(const StepStats& s) {
    auto ema = [](double& v, double x) { v = v < 0 ? x : 0.95 * v + 0.05 * x; };
    if (!s.skipped) ema(smoothed_loss, s.loss), ema(smoothed_epe, s.epe);
    ema(smoothed_seconds, s.seconds);
  }
  void print(const StepStats& s, int64_t total, int64_t last_step_of_run, bool force) const {
    if (!tty && !force) return;
    std::ostringstream line;
    const int64_t done = s.step + 1;
    const int width = 24, filled = static_cast<int>(width * done / std::max<int64_t>(total, 1));
    line << "[" << std::string(filled, '#') << std::string(width - filled, '.') << "] step " << done << "/" << total
         << std::fixed << std::setprecision(3) << " loss " << smoothed_loss << " epe " << smoothed_epe
         << std::scientific << std::setprecision(2) << " lr " << s.learning_rate << std::fixed << std::setprecision(2)
         << " " << smoothed_seconds << " s/step ETA " << duration(smoothed_seconds * double(last_step_of_run - done));
    if (s.skipped) line << " (skipped: " << s.skip_reason << ")";
    std::cerr << (tty ? "\r" : "") << line.str() << (tty ? "   " : "\n") << std::flush;
  }
};

}  // namespace

int train(Trainer& trainer, const RunControl& c, const std::string& data) {
  TrainLog log(c.output, trainer.next_step());
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const auto start = Clock::now();
  const int64_t total = trainer.options().total_steps;
  const int64_t last = c.stop_after > 0 ? std::min(total, trainer.next_step() + c.stop_after) : total;
  Progress progress;
  RunTotals run;
  std::deque<std::pair<double, double>> recent;  // (loss, epe) of the last 100 steps, for the summary
  while (trainer.next_step() < last && !g_stop) {
    const StepStats s = trainer.step();
    progress.update(s);
    ++run.steps;
    if (!s.skipped) {
      recent.emplace_back(s.loss, s.epe);
      if (recent.size() > 100) recent.pop_front();
    }
    run.skipped += s.skipped;
    run.consecutive_skipped = s.skipped ? run.consecutive_skipped + 1 : 0;
    log.append(s);
    if (run.consecutive_skipped >= c.max_skipped) {
      std::ostringstream why;
      why << run.consecutive_skipped << " consecutive steps skipped (the last, step " << s.step << ": " << s.skip_reason
          << "); stopped instead of training on nothing (--max-skipped " << c.max_skipped << "; rows in "
          << log_path(c.output) << ")";
      run.stopped_because = why.str();
      break;
    }
    const bool at_checkpoint = trainer.next_step() % c.checkpoint_every == 0;
    progress.print(s, total, last, at_checkpoint || s.step % c.log_every == 0 || trainer.next_step() == last);
    if (at_checkpoint) save_run(trainer, c.output);
    const double minutes = std::chrono::duration<double>(Clock::now() - start).count() / 60.0;
    if (c.max_minutes > 0 && minutes >= c.max_minutes) break;
  }
  if (progress.tty) std::cerr << '\n';
  save_run(trainer, c.output);
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  for (const auto& [l, e] : recent) run.loss_sum += l, run.epe_sum += e;
  run.recent = static_cast<int64_t>(recent.size());
  write_summary(c.output, trainer, run, data);
  if (!run.stopped_because.empty()) {
    std::cerr << "train: " << run.stopped_because << "\n";
    return 1;
  }
  std::cout << std::fixed << std::setprecision(3) << (g_stop ? "interrupted" : "stopped") << " at step "
            << trainer.next_step() << "/" << total << " after " << run.steps << " steps in " << duration(run.seconds)
            << "; mean loss " << (run.recent ? run.loss_sum / run.recent : 0.0) << ", EPE "
            << (run.recent ? run.epe_sum / run.recent : 0.0) << " px over the last " << run.recent
            << " steps\ncheckpoint " << checkpoint_path(c.output) << "\nmodel " << model_path(c.output) << "\n";
  return g_stop ? 130 : 0;
}

}  // namespace mlg_stereo::train_cli
