// The fused GAPC patch embedding against the module's libtorch path on the same values (the path training
// runs, reached here through columns whose pixels are not contiguous), at tiny_live's and tiny's widths,
// a disparity length that needs padding to the stride and a pixel count that leaves a partial group.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "mlg_stereo/network/gapc_patch_embedding.hpp"
#include "mlg_stereo/network/model_config.hpp"
#include "mlg_stereo/network/ops/patch_embedding_kernel.hpp"

namespace mlg_stereo {
namespace {

TEST(PatchEmbeddingKernel, MatchesTheModulesLibtorchPath) {
  for (const char* name : {"tiny_live", "tiny"}) {
    torch::manual_seed(7);
    const ModelConfig config = load_builtin_config(name);
    GapcPatchEmbedding embedding(config);
    embedding->eval();
    {
      torch::NoGradGuard no_grad;  // LayerNorm weights away from 1 and 0: the kernel must apply them
      embedding->norm->weight.uniform_(0.5, 1.5);
      embedding->norm->bias.uniform_(-0.5, 0.5);
    }
    torch::InferenceMode guard;
    for (const int64_t z : {80, 75}) {
      const int64_t n = 37;
      const auto wide = torch::randn({config.groups, z, 2 * n});
      const auto strided = wide.slice(2, 0, 2 * n, 2);  // pixels 2 apart: the libtorch path
      const auto columns = strided.contiguous();
      ASSERT_FALSE(patch_embedding_kernel_applies(*embedding, strided));
      ASSERT_TRUE(patch_embedding_kernel_applies(*embedding, columns));
      const auto reference = embedding->forward_columns(strided);
      const auto fused = embedding->forward_columns(columns);
      ASSERT_EQ(fused.sizes(), reference.sizes()) << name << " z " << z;
      EXPECT_LT((fused - reference).abs().max().item<double>(), 1e-4) << name << " z " << z;
      EXPECT_GT(reference.abs().mean().item<double>(), 0.1);  // normalised tokens, not zeros
    }
  }
}

TEST(PatchEmbeddingKernel, TrainingKeepsTheLibtorchPath) {
  const ModelConfig config = load_builtin_config("tiny_live");
  GapcPatchEmbedding embedding(config);
  const auto columns = torch::randn({config.groups, 32, 5});
  EXPECT_FALSE(patch_embedding_kernel_applies(*embedding, columns));  // weights want gradients
  EXPECT_THROW(fused_patch_embedding(*embedding, columns), c10::Error);
  embedding->forward_columns(columns).sum().backward();
  EXPECT_TRUE(embedding->norm->weight.grad().defined());
}

}  // namespace
}  // namespace mlg_stereo
