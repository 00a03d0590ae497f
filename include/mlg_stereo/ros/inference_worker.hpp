// One worker thread fed through a single slot. A new frame replaces one that is still waiting (the old one is
// counted as dropped), so a slow matcher lowers the output rate instead of growing a queue and its latency.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "mlg_stereo/ros/stereo_frame.hpp"

namespace mlg_stereo {
namespace ros1 {

class InferenceWorker {
 public:
  using Handler = std::function<void(const StereoFrame&)>;

  explicit InferenceWorker(Handler handler);
  ~InferenceWorker();
  InferenceWorker(const InferenceWorker&) = delete;
  InferenceWorker& operator=(const InferenceWorker&) = delete;

  // Never waits for the handler: only takes the slot's lock.
  void submit(StereoFrame frame);
  // Finishes the frame in progress, discards the waiting one and joins the thread. Idempotent.
  void stop();

  std::uint64_t dropped() const { return dropped_; }
  std::uint64_t processed() const { return processed_; }

 private:
  void run();

  Handler handler_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::optional<StereoFrame> slot_;
  bool stopping_ = false;
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> processed_{0};
  std::thread thread_;  // last: starts after every other member exists
};

}  // namespace ros1
}  // namespace mlg_stereo
