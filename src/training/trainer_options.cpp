// TrainerOptions <-> JSON, through one list of fields so that the two directions cannot drift apart.
#include <set>
#include <sstream>
#include <stdexcept>

#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/training/trainer.hpp"

namespace mlg_stereo {
namespace {

template <typename Visitor>
void for_each_field(TrainerOptions& o, Visitor&& v) {
  v("total_steps", o.total_steps);
  v("batch_size", o.batch_size);
  v("train_iterations", o.train_iterations);
  v("max_disparity", o.max_disparity);
  v("loss_gamma", o.loss.gamma);
  v("loss_literal_gamma", o.loss.literal_gamma);
  v("loss_max_disparity", o.loss.max_disparity);
  auto& a = o.augmentation;
  v("crop_height", a.crop_height);
  v("crop_width", a.crop_width);
  v("aug_spatial", a.spatial);
  v("aug_min_log2_scale", a.min_log2_scale);
  v("aug_max_log2_scale", a.max_log2_scale);
  v("aug_max_log2_stretch", a.max_log2_stretch);
  v("aug_stretch_probability", a.stretch_probability);
  v("aug_max_vertical_jitter", a.max_vertical_jitter);
  v("aug_vertical_jitter_probability", a.vertical_jitter_probability);
  v("aug_colour", a.colour);
  v("aug_brightness", a.brightness);
  v("aug_contrast", a.contrast);
  v("aug_saturation_min", a.saturation_min);
  v("aug_saturation_max", a.saturation_max);
  v("aug_hue", a.hue);
  v("aug_asymmetric_probability", a.asymmetric_probability);
  v("aug_eraser_probability", a.eraser_probability);
  v("learning_rate", o.learning_rate);
  v("adamw_beta1", o.adamw.beta1);
  v("adamw_beta2", o.adamw.beta2);
  v("adamw_epsilon", o.adamw.epsilon);
  v("weight_decay", o.adamw.weight_decay);
  v("clip_norm", o.clip_norm);
  v("freeze_batchnorm", o.freeze_batchnorm);
  v("trainable_backbone_blocks", o.trainable_backbone_blocks);
  v("precision", o.precision);
  v("device", o.device);
  v("seed", o.seed);
  v("scene_height", o.scene_height);
  v("scene_width", o.scene_width);
  v("scene_min_disparity", o.scene_min_disparity);
  v("scene_max_disparity", o.scene_max_disparity);
  v("datasets", o.datasets);
  v("scene_realistic", o.scene_realistic);
  v("warm_start_probability", o.warm_start.probability);
  v("warm_start_max_shift", o.warm_start.max_shift);
  v("warm_start_max_blur", o.warm_start.max_blur);
  v("warm_start_noise_px", o.warm_start.noise_px);
  v("warm_start_hole_fraction", o.warm_start.hole_fraction);
  v("scene_textures", o.scene_textures);
  v("aug_jpeg_probability", a.jpeg_probability);
  v("aug_jpeg_min_quality", a.jpeg_min_quality);
  v("aug_jpeg_max_quality", a.jpeg_max_quality);
  v("unlabelled", o.unlabelled);
  auto& u = o.self_supervised;
  v("self_weight", u.weight);
  v("self_ssim_share", u.ssim_share);
  v("self_smoothness", u.smoothness);
  v("self_left_right", u.left_right);
  v("self_occlusion_tolerance", u.occlusion_tolerance);
  v("teacher", o.teacher);
  v("teacher_iterations", o.teacher_iterations);
  v("teacher_weight", o.teacher_weight);
}

struct Writer {
  JsonValue& j;
  template <typename T>
  void operator()(const char* key, T& field) {
    if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      JsonValue list = JsonValue::array();
      for (const auto& s : field) list.push_back(s);
      j[key] = list;
    } else if constexpr (std::is_same_v<T, uint64_t>) {
      j[key] = std::to_string(field);  // a 64-bit seed does not survive a double
    } else {
      j[key] = field;
    }
  }
};

struct Reader {
  const JsonValue& j;
  const std::string& source;
  std::set<std::string>& known;
  template <typename T>
  void operator()(const char* key, T& field) {
    known.insert(key);
    const JsonValue* v = j.find(key);
    if (!v) return;
    try {
      if constexpr (std::is_same_v<T, std::vector<std::string>>) {
        field.clear();
        for (const auto& s : v->as_array()) field.push_back(s.as_string());
      } else if constexpr (std::is_same_v<T, uint64_t>) {
        field = std::stoull(v->as_string());
      } else if constexpr (std::is_same_v<T, bool>) {
        field = v->as_bool();
      } else if constexpr (std::is_same_v<T, int64_t>) {
        field = v->as_int();
      } else if constexpr (std::is_same_v<T, double>) {
        field = v->as_number();
      } else {
        field = v->as_string();
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(source + ": training option '" + key + "': " + e.what());
    }
  }
};

}  // namespace

std::string trainer_options_to_json(const TrainerOptions& options) {
  TrainerOptions o = options;
  JsonValue j = JsonValue::object();
  for_each_field(o, Writer{j});
  return dump_json(j, 2);
}

TrainerOptions trainer_options_from_json(const std::string& text, const std::string& source) {
  const auto j = parse_json(text);
  if (!j.is_object()) throw std::runtime_error(source + ": training options must be a JSON object");
  TrainerOptions o;
  std::set<std::string> known;
  for_each_field(o, Reader{j, source, known});
  for (const auto& [key, value] : j.as_object()) {
    if (!known.count(key)) throw std::runtime_error(source + ": unknown training option '" + key + "'");
  }
  // The loss covers the network's range (Trainer derives it); options that say otherwise were written when the
  // loss had its own range, and resuming them would change what the run trains.
  if (j.find("loss_max_disparity") && o.loss.max_disparity != static_cast<double>(o.max_disparity)) {
    std::ostringstream m;
    m << source << ": loss_max_disparity " << o.loss.max_disparity << " differs from the network range max_disparity "
      << o.max_disparity << " (written when the loss had a range of its own): the trainer now supervises the "
      << "network's range, so this run cannot continue as it was";
    throw std::runtime_error(m.str());
  }
  return o;
}

}  // namespace mlg_stereo
