#include "mlg_stereo/weights/state_dict.hpp"
#include "checkpoint_builders.hpp"

namespace mlg_stereo {
namespace {

using test::expect_error;

struct HeadImpl : torch::nn::Module {
  HeadImpl() {
    fc = register_module("fc", torch::nn::Linear(4, 2));
    bn = register_module("bn", torch::nn::BatchNorm1d(2));
  }
  torch::nn::Linear fc{nullptr};
  torch::nn::BatchNorm1d bn{nullptr};
};
TORCH_MODULE(Head);

struct NetImpl : torch::nn::Module {
  NetImpl() {
    backbone = register_module("backbone", torch::nn::Linear(3, 4));
    head = register_module("head", Head());
    scale = register_parameter("scale", torch::ones({1}));
  }
  torch::nn::Linear backbone{nullptr};
  Head head{nullptr};
  torch::Tensor scale;
};
TORCH_MODULE(Net);

TensorMap random_like(const TensorMap& m) {
  TensorMap out;
  for (const auto& [k, t] : m) out[k] = t.is_floating_point() ? torch::randn(t.sizes()) : torch::full(t.sizes(), 5, t.options());
  return out;
}

TEST(StateDict, ListsParametersAndBuffersRecursively) {
  Net net;
  const TensorMap sd = state_dict(*net);
  for (const char* k : {"backbone.weight", "backbone.bias", "scale", "head.fc.weight", "head.bn.running_mean",
                        "head.bn.running_var", "head.bn.num_batches_tracked", "head.bn.weight"})
    EXPECT_TRUE(sd.count(k)) << k;
  EXPECT_TRUE(sd.at("scale").is_same(net->scale));  // the module's own tensor, not a copy
}

TEST(StateDict, StrictLoadCopiesEverything) {
  Net net;
  const TensorMap src = random_like(state_dict(*net));
  load_state_dict_strict(*net, src, "src");
  for (const auto& [k, t] : state_dict(*net)) EXPECT_TRUE(torch::equal(t, src.at(k))) << k;
  EXPECT_TRUE(net->backbone->weight.requires_grad());
}

TEST(StateDict, StrictLoadConvertsDtype) {
  Net net;
  TensorMap src = random_like(state_dict(*net));
  src["scale"] = torch::full({1}, 2.5, torch::kHalf);
  load_state_dict_strict(*net, src, "src");
  EXPECT_EQ(net->scale.scalar_type(), torch::kFloat);
  EXPECT_FLOAT_EQ(net->scale.item<float>(), 2.5f);
}

TEST(StateDict, StrictLoadReportsAllProblemsAndChangesNothing) {
  Net net;
  const torch::Tensor before = net->backbone->weight.clone();
  TensorMap src = random_like(state_dict(*net));
  src.erase("head.bn.running_var");
  src.erase("scale");
  src["head.extra"] = torch::zeros({1});
  src["backbone.weight"] = torch::zeros({4, 5});
  src["head.fc.bias"] = torch::zeros({3});
  expect_error([&] { load_state_dict_strict(*net, src, "model.safetensors"); }, "model.safetensors",
               {"2 missing keys", "head.bn.running_var", "scale", "1 unexpected keys", "head.extra",
                "2 shape mismatches", "backbone.weight: expected [4, 3], found [4, 5]",
                "head.fc.bias: expected [2], found [3]"});
  EXPECT_TRUE(torch::equal(net->backbone->weight, before));
}

TEST(StateDict, LongListsAreTruncated) {
  Net net;
  TensorMap src = random_like(state_dict(*net));
  for (int i = 0; i < 30; ++i) src["junk." + std::to_string(i)] = torch::zeros({1});
  expect_error([&] { load_state_dict_strict(*net, src, "src"); }, "src", {"30 unexpected keys", "... and 10 more"});
}

TEST(StateDict, PartialLoadFillsOnlyThePrefix) {
  Net net;
  const torch::Tensor backbone_before = net->backbone->weight.clone();
  const TensorMap head_src = random_like(select_prefix(state_dict(*net), "head"));
  EXPECT_TRUE(head_src.count("fc.weight"));
  load_state_dict_partial(*net, head_src, "head.", "head.pth");
  EXPECT_TRUE(torch::equal(net->head->fc->weight, head_src.at("fc.weight")));
  EXPECT_TRUE(torch::equal(net->head->bn->running_mean, head_src.at("bn.running_mean")));
  EXPECT_TRUE(torch::equal(net->backbone->weight, backbone_before));
}

TEST(StateDict, PartialLoadIsStrictWithinThePrefix) {
  Net net;
  TensorMap head_src = random_like(select_prefix(state_dict(*net), "head"));
  head_src.erase("bn.weight");
  head_src["backbone.weight"] = torch::zeros({4, 3});  // belongs to another module: unexpected here
  expect_error([&] { load_state_dict_partial(*net, head_src, "head", "head.pth"); }, "head.pth",
               {"\"head.\"", "missing keys", "bn.weight", "unexpected keys", "backbone.weight"});
}

TEST(StateDict, PartialLoadUnknownPrefixThrows) {
  Net net;
  expect_error([&] { load_state_dict_partial(*net, {}, "nothing", "x"); }, "x", {"no parameters", "nothing."});
}

}  // namespace
}  // namespace mlg_stereo
