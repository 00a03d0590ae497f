#include "mlg_stereo/ros/inference_worker.hpp"

#include <exception>

#include <ros/console.h>

namespace mlg_stereo {
namespace ros1 {

InferenceWorker::InferenceWorker(Handler handler)
    : handler_(std::move(handler)), thread_([this] { run(); }) {}

InferenceWorker::~InferenceWorker() { stop(); }

void InferenceWorker::submit(StereoFrame frame) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    if (slot_) ++dropped_;  // newest wins: the waiting frame is stale now
    slot_ = std::move(frame);
  }
  wake_.notify_one();
}

void InferenceWorker::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    slot_.reset();
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void InferenceWorker::run() {
  for (;;) {
    StereoFrame frame;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || slot_.has_value(); });
      if (stopping_) return;
      frame = std::move(*slot_);
      slot_.reset();
    }
    // The handler reports its own errors; this only keeps one bad frame from ending the thread.
    try {
      handler_(frame);
    } catch (const std::exception& e) {
      ROS_ERROR("stereo_depth: frame failed: %s", e.what());
    } catch (...) {
      ROS_ERROR("stereo_depth: frame failed with an unknown exception");
    }
    ++processed_;
  }
}

}  // namespace ros1
}  // namespace mlg_stereo
