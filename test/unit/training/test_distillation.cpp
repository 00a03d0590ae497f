// Distillation: a lighter configuration starts from a trained model's tensors where they fit (whole, or the
// leading block), and a teacher's disparity pulls the student towards it (against a run whose teacher has weight
// zero, on the same pairs, from the same weights).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/model/model_file.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/training/distillation.hpp"
#include "mlg_stereo/training/scene_generator.hpp"
#include "mlg_stereo/training/trainer.hpp"
#include "mlg_stereo/weights/state_dict.hpp"
#include "training_test_support.hpp"

namespace mlg_stereo {
namespace {

TEST(Distillation, CopiesWholeTensorsAndLeadingBlocksAndKeepsTheRest) {
  const auto wide_config = load_builtin_config("tiny");
  auto narrow_config = wide_config;
  narrow_config.latent_tokens = 2;  // the latent queries: L x C, a leading block of the teacher's
  narrow_config.radius = 5;         // the lookup grows: the motion encoder's first convolution cannot fit
  auto wide = create_model(wide_config, 1);
  auto narrow = create_model(narrow_config, 2);
  const auto before = state_dict(*narrow);
  std::map<std::string, torch::Tensor> kept_before;
  for (const auto& [name, t] : before) kept_before[name] = t.clone();
  const auto report = copy_overlapping_weights(narrow, wide);
  const auto from = state_dict(*wide);
  int64_t copied = 0, sliced = 0, kept = 0;
  for (const auto& [name, t] : state_dict(*narrow)) {
    const auto it = from.find(name);
    if (it != from.end() && it->second.sizes() == t.sizes()) {
      ++copied;
      EXPECT_TRUE(torch::equal(t, it->second)) << name;
      continue;
    }
    bool fits = it != from.end() && it->second.dim() == t.dim();
    for (int64_t d = 0; fits && d < t.dim(); ++d) fits = t.size(d) <= it->second.size(d);
    if (fits) {
      ++sliced;
      auto block = it->second;
      for (int64_t d = 0; d < t.dim(); ++d) block = block.narrow(d, 0, t.size(d));
      EXPECT_TRUE(torch::equal(t, block)) << name;
    } else {
      ++kept;
      EXPECT_TRUE(torch::equal(t, kept_before.at(name))) << name;
    }
  }
  EXPECT_EQ(report.copied, copied);
  EXPECT_EQ(report.sliced, sliced);
  EXPECT_EQ(report.kept, kept);
  EXPECT_GT(copied, 100);
  EXPECT_GE(sliced, 1);
  EXPECT_GE(kept, 1);
}


TrainerOptions distillation_options(double teacher_weight) {
  TrainerOptions o;
  o.total_steps = 15;
  o.batch_size = 1;
  o.train_iterations = 2;
  o.max_disparity = 64;
  o.learning_rate = 2e-3;
  o.augmentation.crop_height = 64;
  o.augmentation.crop_width = 128;
  o.augmentation.spatial = o.augmentation.colour = false;
  o.augmentation.eraser_probability = o.augmentation.vertical_jitter_probability = 0;
  o.teacher = "teacher";
  o.teacher_iterations = 3;
  o.teacher_weight = teacher_weight;
  return o;
}

// Mean |student - teacher| over the teacher's valid pixels, computed here from the two models' outputs.
double distance_to_teacher(MlgStereo& student, MlgStereo& teacher, const TrainingBatch& b, const TrainerOptions& o) {
  const auto target = teacher_target(teacher, b.left, b.right, o.teacher_iterations, o.max_disparity);
  torch::NoGradGuard no_grad;
  student->eval();
  const auto d = student->forward(b.left, b.right, RunSettings{o.train_iterations, o.max_disparity}).disparity;
  return ((d - target.disparity).abs() * target.valid).sum().item<double>() / target.valid.sum().item<double>();
}

TEST(Distillation, TheTeachersLossPullsTheStudentTowardsIt) {
  SceneGeneratorOptions scene;
  scene.height = 64;
  scene.width = 128;
  scene.max_disparity = 16;
  scene.max_layers = 4;
  auto source = std::make_shared<test::OnePair>(SceneGenerator(scene, 21).sample(0));
  // A teacher far from the ground truth: its own random weights, and 3 of their iterations.
  auto teacher = create_model(load_builtin_config("tiny"), 7);
  std::map<double, double> distance;
  for (const double weight : {0.0, 10.0}) {
    auto student = create_model(load_builtin_config("tiny"), 8);
    const auto o = distillation_options(weight);
    Trainer trainer(student, o, source, teacher);
    const auto b = trainer.batch(0);
    const double start = distance_to_teacher(student, teacher, b, o);
    StepStats last;
    while (!trainer.finished()) last = trainer.step();
    distance[weight] = distance_to_teacher(student, teacher, b, o);
    EXPECT_GT(last.teacher_epe, 0.0);
    EXPECT_EQ(last.loss_teacher == 0.0, weight == 0.0);
    std::cout << "[ distil   ] teacher weight " << weight << ": |student - teacher| " << start << " -> "
              << distance[weight] << " px\n";
  }
  EXPECT_LT(distance[10.0], 0.25 * distance[0.0]);
}

TEST(Distillation, TheTrainerWantsATeacherExactlyWhenTheOptionsNameOne) {
  SceneGeneratorOptions scene;
  scene.height = 64;
  scene.width = 128;
  auto source = std::make_shared<GeneratedSamples>(scene, 1);
  auto o = distillation_options(1.0);
  EXPECT_THROW(Trainer(create_model(load_builtin_config("tiny"), 1), o, source), std::invalid_argument);
  o.teacher.clear();
  EXPECT_THROW(Trainer(create_model(load_builtin_config("tiny"), 1), o, source,
                       create_model(load_builtin_config("tiny"), 2)),
               std::invalid_argument);
  o.teacher = "teacher";
  o.teacher_weight = -1;
  EXPECT_THROW(Trainer(create_model(load_builtin_config("tiny"), 1), o, source,
                       create_model(load_builtin_config("tiny"), 2)),
               std::invalid_argument);
  o.teacher_weight = 1;
  o.teacher_iterations = 0;
  EXPECT_THROW(Trainer(create_model(load_builtin_config("tiny"), 1), o, source,
                       create_model(load_builtin_config("tiny"), 2)),
               std::invalid_argument);
}

}  // namespace
}  // namespace mlg_stereo
