#include "mlg_stereo/weights/pickle_reader.hpp"

#include <cstdio>
#include <cstring>
#include <memory>
#include <unordered_map>
#include <utility>
#include <vector>

#include "detail.hpp"

namespace mlg_stereo {
namespace {

enum class Kind { None, Bool, Int, BigInt, Float, Str, Bytes, Tuple, List, Dict, Global, Storage, Tensor };

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::None: return "None";
    case Kind::Bool: return "bool";
    case Kind::Int: return "int";
    case Kind::BigInt: return "big int";
    case Kind::Float: return "float";
    case Kind::Str: return "str";
    case Kind::Bytes: return "bytes";
    case Kind::Tuple: return "tuple";
    case Kind::List: return "list";
    case Kind::Dict: return "dict";
    case Kind::Global: return "global";
    case Kind::Storage: return "storage";
    case Kind::Tensor: return "tensor";
  }
  return "?";
}

struct Obj;
using Ref = std::shared_ptr<Obj>;

struct Obj {
  explicit Obj(Kind k) : kind(k) {}
  Kind kind;
  int64_t i = 0;                            // Int, Bool
  double f = 0.0;                           // Float
  std::string s;                            // Str, Bytes; Global: "module.name"; Storage: key
  std::vector<Ref> items;                   // Tuple, List
  std::vector<std::pair<Ref, Ref>> pairs;   // Dict, in insertion order (later duplicates win)
  torch::Tensor tensor;                     // Tensor
  torch::ScalarType dtype = torch::kFloat;  // Storage; Global naming a storage class or dtype
  uint64_t numel = 0;                       // Storage
};

struct StorageClass {
  const char* name;
  torch::ScalarType dtype;
};
constexpr StorageClass kStorageClasses[] = {
    {"FloatStorage", torch::kFloat},   {"HalfStorage", torch::kHalf},   {"BFloat16Storage", torch::kBFloat16},
    {"DoubleStorage", torch::kDouble}, {"LongStorage", torch::kLong},   {"IntStorage", torch::kInt},
    {"ShortStorage", torch::kShort},   {"CharStorage", torch::kChar},   {"ByteStorage", torch::kByte},
    {"BoolStorage", torch::kBool},     {"UntypedStorage", torch::kByte},
};
constexpr StorageClass kDtypeGlobals[] = {
    {"float32", torch::kFloat}, {"float", torch::kFloat},   {"float16", torch::kHalf},   {"half", torch::kHalf},
    {"bfloat16", torch::kBFloat16}, {"float64", torch::kDouble}, {"double", torch::kDouble},
    {"int64", torch::kLong},    {"long", torch::kLong},     {"int32", torch::kInt},      {"int", torch::kInt},
    {"int16", torch::kShort},   {"short", torch::kShort},   {"int8", torch::kChar},      {"uint8", torch::kByte},
    {"bool", torch::kBool},
};

const std::string kOrderedDict = "collections.OrderedDict";
const std::string kRebuildTensor = "torch._utils._rebuild_tensor_v2";
const std::string kRebuildParameter = "torch._utils._rebuild_parameter";

class Machine {
 public:
  Machine(const std::string& program, const StorageLoader& loader, const std::string& source, const PickleLimits& limits)
      : p_(program), load_storage_(loader), source_(source), limits_(limits) {}

  // Containers can reference each other deeply or in cycles; emptying them all first makes destruction flat.
  ~Machine() {
    for (const Ref& c : containers_) {
      c->items.clear();
      c->pairs.clear();
    }
  }

  Ref run();
  TensorMap extract(const Ref& root);

 private:
  const std::string& p_;
  const StorageLoader& load_storage_;
  const std::string& source_;
  PickleLimits limits_;
  size_t pos_ = 0;
  size_t op_pos_ = 0;
  std::vector<Ref> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, Ref> memo_;
  std::vector<Ref> containers_;
  uint64_t objects_ = 0;
  uint64_t copied_bytes_ = 0;
  struct LoadedStorage {
    torch::Tensor data;
    bool taken = false;  // handed out without a copy once
  };
  std::unordered_map<std::string, LoadedStorage> storages_;

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(source_ + ": pickle: " + what + " (opcode at byte " + std::to_string(op_pos_) + ")");
  }

  // ---- input
  const unsigned char* take(size_t n) {
    if (p_.size() - pos_ < n) fail("truncated pickle data");
    const auto* ptr = reinterpret_cast<const unsigned char*>(p_.data()) + pos_;
    pos_ += n;
    return ptr;
  }
  uint64_t take_le(int n) { return detail::load_le(take(size_t(n)), n); }
  std::string take_string(uint64_t n) {
    if (p_.size() - pos_ < n) fail("string length " + std::to_string(n) + " runs past the end of the pickle");
    const auto* ptr = take(size_t(n));
    return std::string(reinterpret_cast<const char*>(ptr), size_t(n));
  }
  std::string take_line() {
    const size_t end = p_.find('\n', pos_);
    if (end == std::string::npos || end - pos_ > 256) fail("bad GLOBAL line");
    std::string line = p_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return line;
  }

  // ---- objects and stack
  Ref make(Kind k) {
    if (++objects_ > limits_.max_objects) fail("more than " + std::to_string(limits_.max_objects) + " objects");
    auto r = std::make_shared<Obj>(k);
    if (k == Kind::Tuple || k == Kind::List || k == Kind::Dict) containers_.push_back(r);
    return r;
  }
  Ref make_int(int64_t v) { Ref r = make(Kind::Int); r->i = v; return r; }
  void push(Ref r) {
    if (stack_.size() >= limits_.max_stack) fail("stack deeper than " + std::to_string(limits_.max_stack));
    stack_.push_back(std::move(r));
  }
  Ref pop() {
    if (stack_.size() <= (marks_.empty() ? 0 : marks_.back())) fail("stack underflow");
    Ref r = std::move(stack_.back());
    stack_.pop_back();
    return r;
  }
  Ref& top() {
    if (stack_.size() <= (marks_.empty() ? 0 : marks_.back())) fail("stack underflow");
    return stack_.back();
  }
  // Everything pushed since the last MARK, which is removed.
  std::vector<Ref> pop_mark() {
    if (marks_.empty()) fail("no MARK on the stack");
    const size_t m = marks_.back();
    marks_.pop_back();
    std::vector<Ref> items(std::make_move_iterator(stack_.begin() + std::ptrdiff_t(m)),
                           std::make_move_iterator(stack_.end()));
    stack_.resize(m);
    return items;
  }
  void memo_put(uint64_t index) {
    if (memo_.size() >= limits_.max_memo && !memo_.count(index))
      fail("more than " + std::to_string(limits_.max_memo) + " memo entries");
    memo_[index] = top();
  }
  void memo_get(uint64_t index) {
    auto it = memo_.find(index);
    if (it == memo_.end()) fail("memo index " + std::to_string(index) + " was never stored");
    push(it->second);
  }

  void step(unsigned char op);
  void add_pairs(Obj& dict, std::vector<Ref>& flat);
  void push_long(const unsigned char* bytes, size_t n);
  void push_global(const std::string& module, const std::string& name);
  Ref call(const Ref& callable, const Ref& args);
  Ref persistent_load(const Ref& pid);
  Ref rebuild_tensor(const Ref& args);
  torch::Tensor& storage_data(const Obj& storage, bool& taken);
  const Ref& arg(const Ref& args, size_t i, Kind kind, const char* what);
  std::vector<int64_t> int_tuple(const Ref& t, const char* what);
};

Ref Machine::run() {
  for (;;) {
    op_pos_ = pos_;
    const unsigned char op = *take(1);
    if (op == '.') {
      if (stack_.size() != 1 || !marks_.empty()) fail("STOP with " + std::to_string(stack_.size()) + " stack items");
      return stack_.back();
    }
    step(op);
  }
}

void Machine::step(unsigned char op) {
  switch (op) {
    case 0x80: take(1); return;  // PROTO
    case 0x95: take(8); return;  // FRAME: a framing hint only
    case '}': push(make(Kind::Dict)); return;
    case ']': push(make(Kind::List)); return;
    case ')': push(make(Kind::Tuple)); return;
    case '(':
      if (marks_.size() >= limits_.max_stack) fail("too many MARKs");
      marks_.push_back(stack_.size());
      return;
    case 'N': push(make(Kind::None)); return;
    case 0x88: case 0x89: { Ref b = make(Kind::Bool); b->i = op == 0x88; push(b); return; }
    case 'K': push(make_int(int64_t(take_le(1)))); return;
    case 'M': push(make_int(int64_t(take_le(2)))); return;
    case 'J': push(make_int(int64_t(int32_t(uint32_t(take_le(4)))))); return;
    case 0x8a: { const size_t n = take_le(1); push_long(take(n), n); return; }
    case 0x8b: {
      const uint64_t n = take_le(4);
      if (p_.size() - pos_ < n) fail("LONG4 length runs past the end of the pickle");
      push_long(take(size_t(n)), size_t(n));
      return;
    }
    case 'G': {
      const unsigned char* b = take(8);
      uint64_t bits = 0;
      for (int i = 0; i < 8; ++i) bits = (bits << 8) | b[i];  // big-endian
      Ref f = make(Kind::Float);
      std::memcpy(&f->f, &bits, 8);
      push(f);
      return;
    }
    case 'X': case 0x8c: case 0x8d: case 'B': case 'C': case 0x8e: {
      const int len_bytes = (op == 'X' || op == 'B') ? 4 : (op == 0x8c || op == 'C') ? 1 : 8;
      Ref s = make((op == 'X' || op == 0x8c || op == 0x8d) ? Kind::Str : Kind::Bytes);
      s->s = take_string(take_le(len_bytes));
      push(s);
      return;
    }
    case 't': case 'l': {
      Ref t = make(op == 't' ? Kind::Tuple : Kind::List);
      t->items = pop_mark();
      push(t);
      return;
    }
    case 0x85: case 0x86: case 0x87: {
      const size_t n = size_t(op - 0x84);
      Ref t = make(Kind::Tuple);
      t->items.resize(n);
      for (size_t i = n; i-- > 0;) t->items[i] = pop();
      push(t);
      return;
    }
    case 'd': {
      Ref d = make(Kind::Dict);
      std::vector<Ref> flat = pop_mark();
      add_pairs(*d, flat);
      push(d);
      return;
    }
    case 's': {
      Ref value = pop();
      Ref key = pop();
      std::vector<Ref> flat{key, value};
      add_pairs(*top(), flat);
      return;
    }
    case 'u': {
      std::vector<Ref> flat = pop_mark();
      add_pairs(*top(), flat);
      return;
    }
    case 'a': case 'e': {
      std::vector<Ref> items;
      if (op == 'a') items.push_back(pop());
      else items = pop_mark();
      Obj& list = *top();
      if (list.kind != Kind::List) fail(std::string("APPEND to a ") + kind_name(list.kind));
      for (auto& r : items) list.items.push_back(std::move(r));
      return;
    }
    case 'c': {
      const std::string module = take_line();
      push_global(module, take_line());
      return;
    }
    case 0x93: {
      Ref name = pop();
      Ref module = pop();
      if (name->kind != Kind::Str || module->kind != Kind::Str) fail("STACK_GLOBAL needs two strings");
      push_global(module->s, name->s);
      return;
    }
    case 'R': case 0x81: {
      Ref args = pop();
      Ref callable = pop();
      push(call(callable, args));
      return;
    }
    case 'b': pop(); top(); return;  // BUILD: object state (e.g. an OrderedDict's _metadata) is not needed
    case 'Q': push(persistent_load(pop())); return;
    case 'q': memo_put(take_le(1)); return;
    case 'r': memo_put(take_le(4)); return;
    case 0x94: memo_put(memo_.size()); return;
    case 'h': memo_get(take_le(1)); return;
    case 'j': memo_get(take_le(4)); return;
    case '0': pop(); return;
    case '1': pop_mark(); return;
    case '2': push(top()); return;
    default: break;
  }
  char hex[8];
  std::snprintf(hex, sizeof(hex), "0x%02x", op);
  fail(std::string("unsupported opcode ") + hex);
}

void Machine::add_pairs(Obj& dict, std::vector<Ref>& flat) {
  if (dict.kind != Kind::Dict) fail(std::string("SETITEM on a ") + kind_name(dict.kind));
  if (flat.size() % 2) fail("SETITEMS with an odd number of items");
  for (size_t i = 0; i < flat.size(); i += 2) dict.pairs.emplace_back(std::move(flat[i]), std::move(flat[i + 1]));
}

// Little-endian two's complement; values beyond int64 are kept only as an opaque big int.
void Machine::push_long(const unsigned char* bytes, size_t n) {
  int64_t v = 0;
  bool fits = true;
  if (n > 0) {
    const bool negative = bytes[n - 1] & 0x80;
    for (size_t i = 8; i < n; ++i)
      if (bytes[i] != (negative ? 0xFF : 0x00)) fits = false;
    if (n > 8 && bool(bytes[7] & 0x80) != negative) fits = false;
    uint64_t u = negative ? ~uint64_t(0) : 0;
    for (size_t i = 0; i < std::min<size_t>(n, 8); ++i) {
      u &= ~(uint64_t(0xFF) << (8 * i));
      u |= uint64_t(bytes[i]) << (8 * i);
    }
    v = static_cast<int64_t>(u);
  }
  if (fits) push(make_int(v));
  else push(make(Kind::BigInt));
}

void Machine::push_global(const std::string& module, const std::string& name) {
  const std::string full = module + "." + name;
  Ref g = make(Kind::Global);
  g->s = full;
  if (full == kOrderedDict || full == kRebuildTensor || full == kRebuildParameter) {
    push(g);
    return;
  }
  if (module == "torch") {
    for (const auto& c : kStorageClasses)
      if (name == c.name) { g->dtype = c.dtype; push(g); return; }
    for (const auto& c : kDtypeGlobals)
      if (name == c.name) { g->dtype = c.dtype; push(g); return; }
  }
  fail("forbidden GLOBAL " + full + " (only state-dict tensors are read; nothing is ever executed)");
}

const Ref& Machine::arg(const Ref& args, size_t i, Kind kind, const char* what) {
  if (i >= args->items.size() || args->items[i]->kind != kind)
    fail(std::string("argument ") + std::to_string(i) + " (" + what + ") must be a " + kind_name(kind));
  return args->items[i];
}

Ref Machine::call(const Ref& callable, const Ref& args) {
  if (callable->kind != Kind::Global) fail(std::string("cannot call a ") + kind_name(callable->kind));
  if (args->kind != Kind::Tuple) fail("call arguments must be a tuple");
  if (callable->s == kOrderedDict) {
    Ref d = make(Kind::Dict);
    if (args->items.empty()) return d;
    const Ref& list = args->items[0];
    if (list->kind != Kind::List && list->kind != Kind::Tuple) fail("OrderedDict(...) needs a list of pairs");
    for (const Ref& pair : list->items) {
      if (pair->kind != Kind::Tuple || pair->items.size() != 2) fail("OrderedDict(...) needs a list of pairs");
      d->pairs.emplace_back(pair->items[0], pair->items[1]);
    }
    return d;
  }
  if (callable->s == kRebuildTensor) return rebuild_tensor(args);
  if (callable->s == kRebuildParameter) return arg(args, 0, Kind::Tensor, "data");
  fail("cannot call " + callable->s);
}

Ref Machine::persistent_load(const Ref& pid) {
  if (pid->kind != Kind::Tuple || pid->items.size() < 5 || pid->items[0]->kind != Kind::Str ||
      pid->items[0]->s != "storage")
    fail("persistent id must be ('storage', class, key, location, numel)");
  const Ref& cls = pid->items[1];
  const Ref& key = pid->items[2];
  const Ref& numel = pid->items[4];
  if (cls->kind != Kind::Global || cls->s.size() < 8 || cls->s.compare(cls->s.size() - 7, 7, "Storage") != 0)
    fail("persistent id names no storage class");
  if (key->kind != Kind::Str) fail("storage key must be a string");
  if (numel->kind != Kind::Int || numel->i < 0) fail("storage \"" + key->s + "\": bad element count");
  Ref s = make(Kind::Storage);
  s->s = key->s;
  s->dtype = cls->dtype;
  s->numel = static_cast<uint64_t>(numel->i);
  return s;
}

torch::Tensor& Machine::storage_data(const Obj& storage, bool& taken) {
  auto it = storages_.find(storage.s);
  if (it == storages_.end()) {
    torch::Tensor data = load_storage_(storage.s, storage.dtype, storage.numel);
    if (data.scalar_type() != storage.dtype || uint64_t(data.numel()) != storage.numel)
      fail("storage \"" + storage.s + "\" loaded with the wrong size or type");
    it = storages_.emplace(storage.s, LoadedStorage{data, false}).first;
  } else if (it->second.data.scalar_type() != storage.dtype || uint64_t(it->second.data.numel()) != storage.numel) {
    fail("storage \"" + storage.s + "\" is referenced with different types or sizes");
  }
  taken = it->second.taken;
  it->second.taken = true;
  return it->second.data;
}

std::vector<int64_t> Machine::int_tuple(const Ref& t, const char* what) {
  if (t->kind != Kind::Tuple || t->items.size() > 64) fail(std::string(what) + " must be a tuple of at most 64 ints");
  std::vector<int64_t> v;
  for (const Ref& x : t->items) {
    if (x->kind != Kind::Int || x->i < 0) fail(std::string(what) + " must hold non-negative ints");
    v.push_back(x->i);
  }
  return v;
}

// Row-major strides (dims of size 1 may carry any stride).
bool is_contiguous(const std::vector<int64_t>& size, const std::vector<int64_t>& stride) {
  int64_t expected = 1;
  for (size_t d = size.size(); d-- > 0;) {
    if (size[d] != 1 && stride[d] != expected) return false;
    expected *= size[d];
  }
  return true;
}

// _rebuild_tensor_v2(storage, storage_offset, size, stride, requires_grad, backward_hooks[, metadata])
Ref Machine::rebuild_tensor(const Ref& args) {
  const Obj& storage = *arg(args, 0, Kind::Storage, "storage");
  const int64_t offset = arg(args, 1, Kind::Int, "storage_offset")->i;
  const std::vector<int64_t> size = int_tuple(arg(args, 2, Kind::Tuple, "size"), "size");
  const std::vector<int64_t> stride = int_tuple(arg(args, 3, Kind::Tuple, "stride"), "stride");
  const std::string where = "tensor on storage \"" + storage.s + "\" with size " + detail::shape_string(size);
  if (offset < 0 || size.size() != stride.size()) fail(where + ": bad offset or stride");
  const auto numel = detail::checked_numel(size);
  if (!numel) fail(where + ": element count overflows");
  Ref t = make(Kind::Tensor);
  if (*numel == 0) {
    t->tensor = torch::empty(size, torch::TensorOptions().dtype(storage.dtype));
    return t;
  }
  // The last element addressed must lie inside the storage.
  uint64_t last = uint64_t(offset);
  for (size_t d = 0; d < size.size(); ++d) {
    const auto span = detail::checked_mul(uint64_t(size[d] - 1), uint64_t(stride[d]));
    const auto sum = span ? detail::checked_add(last, *span) : std::nullopt;
    if (!sum) fail(where + ": extent overflows");
    last = *sum;
  }
  if (last >= storage.numel)
    fail(where + ", offset " + std::to_string(offset) + " and stride " + detail::shape_string(stride) +
         " reaches element " + std::to_string(last) + " of a storage with " + std::to_string(storage.numel));
  bool taken = false;
  torch::Tensor& data = storage_data(storage, taken);
  if (!taken && offset == 0 && *numel == storage.numel && is_contiguous(size, stride)) {
    t->tensor = data.view(size);  // the whole storage, already owned: no copy
    return t;
  }
  const uint64_t bytes = *numel * uint64_t(c10::elementSize(storage.dtype));
  copied_bytes_ += bytes;
  if (copied_bytes_ > limits_.max_copied_bytes)
    fail(where + ": tensor views would copy more than " + std::to_string(limits_.max_copied_bytes) + " bytes");
  t->tensor = data.as_strided(size, stride, offset).clone(at::MemoryFormat::Contiguous);
  return t;
}

// ---- result

bool is_str(const Ref& r) { return r->kind == Kind::Str; }

bool holds_tensors(const Ref& r) {
  if (r->kind != Kind::Dict) return false;
  for (const auto& kv : r->pairs)
    if (is_str(kv.first) && kv.second->kind == Kind::Tensor) return true;
  return false;
}

TensorMap Machine::extract(const Ref& root) {
  if (root->kind != Kind::Dict) fail(std::string("the pickled object is a ") + kind_name(root->kind) + ", not a dict");
  for (const char* wrapper : {"model", "state_dict", "teacher", "student"}) {
    Ref found;
    for (const auto& kv : root->pairs)
      if (is_str(kv.first) && kv.first->s == wrapper) found = kv.second;
    if (!found || !holds_tensors(found)) continue;
    TensorMap out;
    for (const auto& kv : found->pairs)
      if (is_str(kv.first) && kv.second->kind == Kind::Tensor) out[kv.first->s] = kv.second->tensor;
    return out;
  }
  TensorMap out;
  for (const auto& kv : root->pairs) {
    if (!is_str(kv.first)) continue;
    if (kv.second->kind == Kind::Tensor) out[kv.first->s] = kv.second->tensor;
    if (kv.second->kind != Kind::Dict) continue;
    for (const auto& inner : kv.second->pairs)
      if (is_str(inner.first) && inner.second->kind == Kind::Tensor)
        out[kv.first->s + "." + inner.first->s] = inner.second->tensor;
  }
  return out;
}

}  // namespace

TensorMap unpickle_tensors(const std::string& program, const StorageLoader& load_storage, const std::string& source,
                           const PickleLimits& limits) {
  Machine machine(program, load_storage, source, limits);
  return machine.extract(machine.run());
}

}  // namespace mlg_stereo
