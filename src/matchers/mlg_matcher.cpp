#include "mlg_stereo/matchers/mlg_matcher.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <iostream>
#include <stdexcept>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/cpu_autocast.hpp"
#include "mlg_stereo/common/cpu_threads.hpp"
#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/io/image_io.hpp"
#include "mlg_stereo/matchers/learned_refinement.hpp"
#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/ops/channels_last.hpp"
#include "mlg_stereo/network/ops/operator_check.hpp"
#include "mlg_stereo/network/stage_timer.hpp"

namespace mlg_stereo {
namespace {

// Any supported cv::Mat -> 1 x 3 x H x W float RGB in [0, 255] (mono replicated, 16-bit scaled down).
torch::Tensor to_rgb_tensor(const cv::Mat& image, const char* which) {
  cv::Mat rgb;
  switch (image.type()) {
    case CV_8UC1: cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB); break;
    case CV_8UC3: cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB); break;
    case CV_8UC4: cv::cvtColor(image, rgb, cv::COLOR_BGRA2RGB); break;
    case CV_16UC1: {
      cv::Mat eight;
      image.convertTo(eight, CV_8U, 1.0 / 257.0);
      cv::cvtColor(eight, rgb, cv::COLOR_GRAY2RGB);
      break;
    }
    default:
      throw std::invalid_argument(std::string("mlg: ") + which + " image has unsupported type " +
                                  std::to_string(image.type()) + " (expected 8UC1, 8UC3, 8UC4 or 16UC1)");
  }
  auto t = torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8).clone();  // H x W x 3
  return t.permute({2, 0, 1}).unsqueeze(0).to(torch::kFloat32);
}

// A warm start's CV_32FC1 disparity -> 1 x 1 x H x W on the device; undefined when there is none.
torch::Tensor to_initial_tensor(const cv::Mat& initial, const cv::Size& size, const torch::Device& device,
                                torch::ScalarType dtype) {
  if (initial.empty()) return {};
  if (initial.type() != CV_32FC1 || initial.size() != size) {
    throw std::invalid_argument("mlg: initial disparity must be CV_32FC1 of the images' size " +
                                std::to_string(size.width) + "x" + std::to_string(size.height) + ", got type " +
                                std::to_string(initial.type()) + " " + std::to_string(initial.cols) + "x" +
                                std::to_string(initial.rows));
  }
  const cv::Mat dense = initial.isContinuous() ? initial : initial.clone();
  auto t = torch::from_blob(dense.data, {1, 1, dense.rows, dense.cols}, torch::kFloat32).clone();
  return t.to(device, dtype);
}

class MlgMatcher : public StereoMatcher {
 public:
  MlgMatcher(MlgStereo model, torch::Device device, torch::ScalarType dtype, std::string label,
             int trained_max_disparity, FullResolutionRefinement refinement, const std::string& sgbm_preset)
      : model_(std::move(model)), refinement_(std::move(refinement)), device_(device),
        dtype_(storage_dtype(dtype, device)), autocast_(uses_cpu_autocast(dtype, device)), label_(std::move(label)),
        trained_max_disparity_(trained_max_disparity), stages_(standard_stages(learned_refinement_stage(refinement_), sgbm_preset)) {
    prepare_for_inference(model_, refinement_, device_, dtype);
  }

  std::string name() const override { return "mlg (" + label_ + ")"; }
  int trained_max_disparity() const override { return trained_max_disparity_; }
  int minimum_side() const override { return 64; }
  const DisparityStages& stages() const override { return stages_; }
  std::string runtime_report() const override { return operator_report().summary(); }
  bool runtime_all_right() const override { return operator_report().all_right(); }

  MatchResult match(const cv::Mat& left, const cv::Mat& right, const MatchOptions& options) override {
    if (left.empty() || right.empty()) throw std::invalid_argument("mlg: empty input image");
    if (left.size() != right.size()) {
      throw std::invalid_argument("mlg: left " + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                                  " and right " + std::to_string(right.cols) + "x" + std::to_string(right.rows) +
                                  " differ in size");
    }
    if (left.cols < 64 || left.rows < 64) throw std::invalid_argument("mlg: images must be at least 64x64");
    RunSettings settings;
    settings.iterations = options.iterations;
    if (options.max_disparity <= 0) throw std::invalid_argument("mlg: max_disparity must be > 0");
    // The cost volumes work in steps of 32 input pixels: round the range up, within the network's 32..768.
    settings.max_disparity = std::clamp((options.max_disparity + 31) / 32 * 32, 32, 768);
    validate_run_settings(settings);
    const auto start = std::chrono::steady_clock::now();
    auto last = start;
    if (options.time_budget_ms > 0) {
      // The next iteration is assumed to take as long as the last one; the stage timer has waited for the
      // device, so on CUDA the clock sees finished work.
      settings.stop_after = [&, budget = options.time_budget_ms](int64_t done) {
        const auto now = std::chrono::steady_clock::now();
        if (done == 0) {  // the refinement starts: the time of an iteration is measured from here
          last = now;
          return false;
        }
        const double elapsed = std::chrono::duration<double, std::milli>(now - start).count();
        const double step = std::chrono::duration<double, std::milli>(now - last).count();
        last = now;
        return elapsed + step > budget;
      };
    }

    settings.convergence_px = std::max(0.0, options.convergence_px);

    torch::InferenceMode guard;
    StageTimer timer(device_);
    auto l = to_rgb_tensor(left, "left").to(device_, dtype_);
    auto r = to_rgb_tensor(right, "right").to(device_, dtype_);
    settings.initial_disparity = to_initial_tensor(options.initial_disparity, left.size(), device_, dtype_);
    timer.mark("upload");
    settings.bf16_features = autocast_;
    auto out = model_->forward(l, r, settings, &timer);
    timer.mark("upsampling");  // the network's last stage, to the matched images' size
    auto disp = out.disparity.to(torch::kCPU, torch::kFloat32).contiguous();  // 1 x 1 x H x W
    auto conf = out.confidence.to(torch::kCPU, torch::kFloat32).contiguous();
    timer.mark("download");

    MatchResult result;
    result.disparity = cv::Mat(left.rows, left.cols, CV_32FC1);
    std::memcpy(result.disparity.data, disp.data_ptr<float>(), sizeof(float) * disp.numel());
    result.confidence = cv::Mat(left.rows, left.cols, CV_32FC1);
    std::memcpy(result.confidence.data, conf.data_ptr<float>(), sizeof(float) * conf.numel());
    result.max_disparity_used = static_cast<int>(out.max_disparity_used);
    result.iterations_used = static_cast<int>(out.iterations_used);
    result.last_update_px = out.last_update_px;
    result.warm_started = settings.initial_disparity.defined();
    result.stage_ms = timer.stages_ms();
    return result;
  }

 private:
  MlgStereo model_;
  FullResolutionRefinement refinement_;  // null when the model file has none
  torch::Device device_;
  torch::ScalarType dtype_;  // of the weights and inputs
  bool autocast_;            // bf16 on the CPU: fp32 weights, the feature network under bf16 autocast
  std::string label_;
  int trained_max_disparity_ = 0;
  DisparityStages stages_;
};

// The model file's trained range: its trained_max_disparity, or for files written before that key existed the
// scene range of the trainer options they carry; 0 when neither is there (a file not written by the trainer).
int trained_range(const LoadedModel& loaded) {
  try {
    const auto it = loaded.metadata.find(kMetaTrainedMaxDisparity);
    if (it != loaded.metadata.end()) return std::max(0, std::stoi(it->second));
    const auto options = loaded.metadata.find("trainer_options");
    if (options == loaded.metadata.end()) return 0;
    return std::max(0, static_cast<int>(parse_json(options->second).number_or("scene_max_disparity", 0.0)));
  } catch (const std::exception&) {
    return 0;  // unreadable metadata: no automatic scaling rather than a wrong one
  }
}

}  // namespace

std::unique_ptr<StereoMatcher> create_mlg_matcher(const MatcherSpec& spec) {
  const auto device = parse_device(spec.device);
  const auto dtype = parse_precision(spec.precision, device);
  // libtorch reported one thread on this 2-core machine: set it explicitly.
  configure_cpu_runtime(spec.num_threads);
  if (!spec.model.empty()) {
    auto loaded = load_model(spec.model);
    return std::make_unique<MlgMatcher>(loaded.model, device, dtype, spec.model, trained_range(loaded),
                                        loaded.refinement, spec.fusion_sgbm_preset);
  }
  if (spec.config.empty()) {
    const auto shipped = require_default_model();
    auto loaded = load_model(shipped);
    return std::make_unique<MlgMatcher>(loaded.model, device, dtype, shipped, trained_range(loaded),
                                        loaded.refinement, spec.fusion_sgbm_preset);
  }
  std::cerr << "warning: mlg backend runs configuration '" << spec.config
            << "' with RANDOM weights: the output is not depth (plumbing and speed checks only)\n";
  return std::make_unique<MlgMatcher>(create_model(load_builtin_config(spec.config)), device, dtype,
                                      spec.config + ", random weights", 0, nullptr, spec.fusion_sgbm_preset);
}

}  // namespace mlg_stereo
