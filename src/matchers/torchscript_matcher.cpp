#include "mlg_stereo/matchers/torchscript_matcher.hpp"

#include <chrono>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include <torch/script.h>
#include <torch/torch.h>

#include "mlg_stereo/matchers/disparity_stages.hpp"
#include "mlg_stereo/common/compute_options.hpp"
#include "mlg_stereo/common/cpu_threads.hpp"
#include "mlg_stereo/io/image_io.hpp"

namespace mlg_stereo {
namespace {

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// c10::Error messages carry a C++ backtrace after the first line; users need only the first line.
std::string first_line(const std::string& text) { return text.substr(0, text.find('\n')); }

std::string shape_string(const torch::Tensor& t) {
  std::ostringstream s;
  s << t.sizes();
  return s.str();
}

// BGR or grey 8-bit image -> 1x3xHxW float RGB 0..255.
torch::Tensor to_tensor(const cv::Mat& image) {
  const cv::Mat bgr = to_bgr8(image);
  cv::Mat contiguous = bgr.isContinuous() ? bgr : bgr.clone();
  torch::Tensor hwc = torch::from_blob(contiguous.data, {bgr.rows, bgr.cols, 3}, torch::kUInt8);
  return hwc.flip({2}).permute({2, 0, 1}).unsqueeze(0).to(torch::kFloat32).contiguous();
}

class TorchScriptMatcher final : public StereoMatcher {
 public:
  TorchScriptMatcher(torch::jit::Module module, torch::Device device, torch::Dtype dtype, std::string path,
                     const std::string& sgbm_preset)
      : module_(std::move(module)), device_(device), dtype_(dtype), path_(std::move(path)),
        stages_(standard_stages(nullptr, sgbm_preset)) {}

  std::string name() const override { return "torchscript"; }
  const DisparityStages& stages() const override { return stages_; }

  MatchResult match(const cv::Mat& left, const cv::Mat& right, const MatchOptions&) override {
    if (left.empty() || right.empty()) throw std::invalid_argument("torchscript: empty input image");
    if (left.size() != right.size()) throw std::invalid_argument("torchscript: left and right images differ in size");
    torch::NoGradGuard no_grad;
    MatchResult result;
    auto start = std::chrono::steady_clock::now();
    const torch::Tensor l = to_tensor(left).to(device_, dtype_);
    const torch::Tensor r = to_tensor(right).to(device_, dtype_);
    result.stage_ms["preprocess"] = ms_since(start);

    start = std::chrono::steady_clock::now();
    const torch::Tensor out = forward(l, r);
    result.stage_ms["forward"] = ms_since(start);

    start = std::chrono::steady_clock::now();
    result.disparity = to_disparity(out, left.rows, left.cols);
    result.stage_ms["postprocess"] = ms_since(start);
    return result;
  }

 private:
  torch::Tensor forward(const torch::Tensor& l, const torch::Tensor& r) {
    torch::jit::IValue output;
    try {
      output = module_.forward({l, r});
    } catch (const c10::Error& e) {
      throw std::runtime_error("torchscript module " + path_ + " failed: " + first_line(e.what()));
    } catch (const std::exception& e) {
      throw std::runtime_error("torchscript module " + path_ + " failed: " + first_line(e.what()));
    }
    if (!output.isTensor()) {
      throw std::runtime_error("torchscript module " + path_ + " returned " + output.tagKind() +
                               ", expected a disparity tensor 1x1xHxW, 1xHxW or HxW");
    }
    return output.toTensor();
  }

  cv::Mat to_disparity(const torch::Tensor& out, int rows, int cols) const {
    torch::Tensor t = out;
    while (t.dim() > 2 && t.size(0) == 1) t = t.squeeze(0);
    if (t.dim() != 2 || t.size(0) != rows || t.size(1) != cols) {
      std::ostringstream msg;
      msg << "torchscript module " << path_ << " returned shape " << shape_string(out) << ", expected [1, 1, "
          << rows << ", " << cols << "], [1, " << rows << ", " << cols << "] or [" << rows << ", " << cols << "]";
      throw std::runtime_error(msg.str());
    }
    const torch::Tensor cpu = t.to(torch::kCPU, torch::kFloat32).contiguous();
    cv::Mat disparity(rows, cols, CV_32FC1);
    std::memcpy(disparity.data, cpu.data_ptr<float>(), sizeof(float) * static_cast<std::size_t>(rows) * cols);
    return disparity;
  }

  torch::jit::Module module_;
  torch::Device device_;
  torch::Dtype dtype_;
  std::string path_;
  DisparityStages stages_;
};

torch::jit::Module load_module(const std::string& path, const torch::Device& device, torch::Dtype dtype) {
  if (path.empty()) throw std::runtime_error("torchscript backend needs a model file (--model FILE.pt)");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::runtime_error("torchscript model not found: " + path);
  try {
    torch::jit::Module module = torch::jit::load(path, device);
    module.eval();
    module.to(dtype);
    return module;
  } catch (const c10::Error& e) {
    throw std::runtime_error("cannot load TorchScript model " + path + ": " + first_line(e.what()));
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot load TorchScript model " + path + ": " + first_line(e.what()));
  }
}

}  // namespace

std::unique_ptr<StereoMatcher> create_torchscript_matcher(const MatcherSpec& spec) {
  const torch::Device device = parse_device(spec.device);
  // bf16 on the CPU is measured for the mlg backend's feature network only: a whole TorchScript network
  // runs fp32 there, whether asked for auto or refused for bf16.
  if (device.is_cpu() && spec.precision == "bf16") {
    throw std::invalid_argument("torchscript: precision 'bf16' needs a CUDA device; use fp32 or auto on the CPU");
  }
  const torch::Dtype dtype = device.is_cpu() && spec.precision == "auto" ? torch::kFloat32
                                                                           : parse_precision(spec.precision, device);
  configure_cpu_runtime(spec.num_threads);
  torch::jit::Module module = load_module(spec.model, device, dtype);
  return std::make_unique<TorchScriptMatcher>(std::move(module), device, dtype, spec.model, spec.fusion_sgbm_preset);
}

}  // namespace mlg_stereo
