// Builds real torch.save checkpoints with Debian's python3-torch, once per test run.
#include <cstring>

#include "checkpoint_builders.hpp"

namespace mlg_stereo::test {
namespace {

// A DINOv2-shaped module (D=32, 2 blocks, 4x4 position grid) whose state_dict() is saved exactly as
// training code does, plus dicts exercising nesting, shared storages, views and every storage type.
const char* kScript = R"PY(
import collections, os, sys
import torch, torch.nn as nn

out = sys.argv[1]
torch.manual_seed(0)
D = 32

class LS(nn.Module):
    def __init__(s):
        super().__init__(); s.gamma = nn.Parameter(torch.randn(D))
class Attn(nn.Module):
    def __init__(s):
        super().__init__(); s.qkv = nn.Linear(D, 3 * D); s.proj = nn.Linear(D, D)
class Mlp(nn.Module):
    def __init__(s):
        super().__init__(); s.fc1 = nn.Linear(D, 4 * D); s.fc2 = nn.Linear(4 * D, D)
class Block(nn.Module):
    def __init__(s):
        super().__init__()
        s.norm1 = nn.LayerNorm(D); s.attn = Attn(); s.ls1 = LS()
        s.norm2 = nn.LayerNorm(D); s.mlp = Mlp(); s.ls2 = LS()
class PatchEmbed(nn.Module):
    def __init__(s):
        super().__init__(); s.proj = nn.Conv2d(3, D, 14, 14)
class BlockChunk(nn.ModuleList):
    pass
class ViT(nn.Module):
    def __init__(s, registers=0, chunked=False):
        super().__init__()
        s.cls_token = nn.Parameter(torch.randn(1, 1, D))
        s.pos_embed = nn.Parameter(torch.randn(1, 17, D))
        if registers:
            s.register_tokens = nn.Parameter(torch.randn(1, registers, D))
        s.mask_token = nn.Parameter(torch.zeros(1, D))
        s.patch_embed = PatchEmbed()
        blocks = [Block(), Block()]
        if chunked:  # block_chunks=2: chunk i holds Identity placeholders, then its blocks
            s.blocks = nn.ModuleList([BlockChunk([blocks[0]]), BlockChunk([nn.Identity(), blocks[1]])])
        else:
            s.blocks = nn.ModuleList(blocks)
        s.norm = nn.LayerNorm(D)
        with torch.no_grad():
            for p in s.parameters():
                p.normal_()

def dump(name, tensors):
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, 'index.txt'), 'w') as index:
        for k, v in tensors.items():
            v = v.detach().contiguous()
            index.write(k + ' ' + str(v.dtype) + ' ' + ' '.join(str(s) for s in v.shape) + '\n')
            raw = v.view(torch.int16) if v.dtype == torch.bfloat16 else v
            raw.numpy().tofile(os.path.join(d, k + '.bin'))

for name, model in [('plain', ViT()), ('reg4', ViT(registers=4)), ('chunked', ViT(chunked=True))]:
    sd = model.state_dict()
    torch.save(sd, os.path.join(out, name + '.pth'))
    dump(name, sd)

sd = ViT().state_dict()
torch.save({'model': sd, 'epoch': 7, 'args': {'lr': 0.5}}, os.path.join(out, 'nested.pth'))
dump('nested', sd)

base = torch.arange(24, dtype=torch.float32).reshape(4, 6)
misc = collections.OrderedDict()
misc['view'] = base[1:3, 2:5]          # storage offset 8, strides (6, 1)
misc['base'] = base                    # the whole shared storage
misc['transposed'] = base.t()          # strides (1, 6)
misc['half'] = torch.randn(3, 4).half()
misc['bf16'] = torch.randn(5).bfloat16()
misc['f64'] = torch.randn(2, 2, dtype=torch.float64)
misc['i64'] = torch.arange(-3, 3)
misc['i32'] = torch.arange(7, dtype=torch.int32) * -1000
misc['i16'] = torch.arange(5, dtype=torch.int16)
misc['i8'] = torch.tensor([-128, 0, 127], dtype=torch.int8)
misc['u8'] = torch.tensor([0, 200, 255], dtype=torch.uint8)
misc['flags'] = torch.tensor([True, False, True])
misc['scalar'] = torch.tensor(2.5)
misc['empty'] = torch.zeros(0, 3)
misc['param'] = nn.Parameter(torch.randn(2, 3))
misc['meta'] = {'x': 1.5, 'big': 2 ** 70, 'name': 'hi', 'list': [1, (2, 3)], 'none': None}
misc['sub'] = {'a': torch.ones(2), 'b': 3}
torch.save(misc, os.path.join(out, 'misc.pth'))
flat = {k: v for k, v in misc.items() if isinstance(v, torch.Tensor)}
flat['sub.a'] = misc['sub']['a']
dump('misc', flat)
)PY";

PythonCheckpoints build() {
  PythonCheckpoints c;
  if (std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") != 0) {
    c.why = "/usr/bin/python3 cannot import torch (install python3-torch): skipping real torch.save checkpoints";
    return c;
  }
  c.dir = temp_path("pyckpt");
  const std::string script = temp_path("pyckpt.py");  // c.dir + ".py", removed at exit
  write_file(script, kScript);
  std::system(("rm -rf '" + c.dir + "' && mkdir -p '" + c.dir + "'").c_str());
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + c.dir + "' 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    c.why = "the checkpoint script failed: " + cmd;
    ADD_FAILURE() << c.why;  // python3-torch is there, so this is a real problem
    return c;
  }
  c.available = true;
  return c;
}

}  // namespace

const PythonCheckpoints& python_checkpoints() {
  static const PythonCheckpoints c = build();
  return c;
}

torch::Tensor python_tensor(const std::string& name, const std::string& key, const torch::Tensor& like) {
  const std::string bytes = read_file(python_checkpoints().dir + "/" + name + "/" + key + ".bin");
  torch::Tensor t = torch::empty(like.sizes(), torch::TensorOptions().dtype(like.scalar_type()));
  if (bytes.size() != t.nbytes()) {
    ADD_FAILURE() << name << "/" << key << ": python wrote " << bytes.size() << " bytes, expected " << t.nbytes();
    return t;
  }
  if (!bytes.empty()) std::memcpy(t.data_ptr(), bytes.data(), bytes.size());
  return t;
}

}  // namespace mlg_stereo::test
