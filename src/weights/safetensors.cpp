#include "mlg_stereo/weights/safetensors.hpp"

#include <algorithm>

#include "detail.hpp"
#include "mlg_stereo/common/atomic_file.hpp"
#include "mlg_stereo/common/json.hpp"

namespace mlg_stereo {
namespace {

struct DtypeInfo {
  const char* name;
  torch::ScalarType type;
  uint64_t itemsize;
};

constexpr DtypeInfo kDtypes[] = {
    {"F64", torch::kDouble, 8}, {"F32", torch::kFloat, 4}, {"F16", torch::kHalf, 2},
    {"BF16", torch::kBFloat16, 2}, {"I64", torch::kLong, 8}, {"I32", torch::kInt, 4},
    {"I16", torch::kShort, 2}, {"I8", torch::kChar, 1}, {"U8", torch::kByte, 1},
    {"BOOL", torch::kBool, 1},
};

const DtypeInfo* dtype_by_name(const std::string& name) {
  for (const auto& d : kDtypes)
    if (name == d.name) return &d;
  return nullptr;
}

const DtypeInfo* dtype_by_type(torch::ScalarType t) {
  for (const auto& d : kDtypes)
    if (t == d.type) return &d;
  return nullptr;
}

const std::string kMetadataKey = "__metadata__";

}  // namespace

void save_safetensors(const std::string& path, const TensorMap& tensors,
                      const std::map<std::string, std::string>& metadata) {
  JsonObject header;
  std::vector<torch::Tensor> payload;
  uint64_t offset = 0;
  for (const auto& [name, tensor] : tensors) {
    if (name == kMetadataKey) throw std::runtime_error(path + ": tensor name \"__metadata__\" is reserved");
    if (!tensor.defined()) throw std::runtime_error(path + ": tensor \"" + name + "\" is undefined");
    const DtypeInfo* d = dtype_by_type(tensor.scalar_type());
    if (!d)
      throw std::runtime_error(path + ": tensor \"" + name + "\" has dtype " +
                               std::string(c10::toString(tensor.scalar_type())) + ", which safetensors files here do not support");
    torch::Tensor t = tensor.detach().to(torch::kCPU).contiguous();
    const uint64_t bytes = static_cast<uint64_t>(t.numel()) * d->itemsize;
    JsonArray shape;
    for (const int64_t s : t.sizes()) shape.emplace_back(s);
    JsonObject entry;
    entry["dtype"] = d->name;
    entry["shape"] = JsonValue(std::move(shape));
    entry["data_offsets"] = JsonValue(JsonArray{JsonValue(offset), JsonValue(offset + bytes)});
    header[name] = JsonValue(std::move(entry));
    payload.push_back(std::move(t));
    offset += bytes;
  }
  if (!metadata.empty()) {
    JsonObject meta;
    for (const auto& [k, v] : metadata) meta[k] = v;
    header[kMetadataKey] = JsonValue(std::move(meta));
  }
  std::string text = dump_json(JsonValue(std::move(header)));
  text.append((8 - text.size() % 8) % 8, ' ');  // data then starts 8-byte aligned

  // Through a temporary name, fsync and rename: a crash never leaves a half-written weights file in place.
  uint8_t length[8];
  for (int i = 0; i < 8; ++i) length[i] = static_cast<uint8_t>(uint64_t(text.size()) >> (8 * i));
  std::vector<ByteSpan> spans{{length, 8}, {text.data(), text.size()}};
  for (const auto& t : payload) spans.push_back({t.data_ptr(), t.nbytes()});
  write_file_atomically(path, spans);
}

namespace {

struct Entry {
  std::string name;
  const DtypeInfo* dtype;
  std::vector<int64_t> shape;
  uint64_t begin, end;
};

std::map<std::string, std::string> parse_metadata(const std::string& path, const JsonValue& v) {
  if (!v.is_object()) throw std::runtime_error(path + ": \"__metadata__\" must be an object, found " + v.type_name());
  std::map<std::string, std::string> meta;
  for (const auto& [k, value] : v.as_object()) {
    if (!value.is_string())
      throw std::runtime_error(path + ": metadata \"" + k + "\" must be a string, found " + value.type_name());
    meta[k] = value.as_string();
  }
  return meta;
}

// Validates one header entry; data_size is the byte count after the header.
Entry parse_entry(const std::string& path, const std::string& name, const JsonValue& v, uint64_t data_size) {
  const std::string where = path + ": tensor \"" + name + "\": ";
  if (!v.is_object()) throw std::runtime_error(where + "entry must be an object, found " + v.type_name());
  const JsonValue* dtype = v.find("dtype");
  const JsonValue* shape = v.find("shape");
  const JsonValue* offsets = v.find("data_offsets");
  if (!dtype || !shape || !offsets) throw std::runtime_error(where + "needs dtype, shape and data_offsets");
  if (!dtype->is_string()) throw std::runtime_error(where + "dtype must be a string");
  Entry e{name, dtype_by_name(dtype->as_string()), {}, 0, 0};
  if (!e.dtype) throw std::runtime_error(where + "unsupported dtype \"" + dtype->as_string() + "\"");
  if (!shape->is_array() || shape->size() > 64) throw std::runtime_error(where + "shape must be an array of at most 64 integers");
  for (const JsonValue& d : shape->as_array()) {
    if (!d.is_int() || d.as_int() < 0) throw std::runtime_error(where + "shape entries must be non-negative integers");
    e.shape.push_back(d.as_int());
  }
  if (!offsets->is_array() || offsets->size() != 2 || !offsets->at(0).is_int() || !offsets->at(1).is_int() ||
      offsets->at(0).as_int() < 0 || offsets->at(1).as_int() < 0)
    throw std::runtime_error(where + "data_offsets must be two non-negative integers");
  e.begin = static_cast<uint64_t>(offsets->at(0).as_int());
  e.end = static_cast<uint64_t>(offsets->at(1).as_int());
  if (e.begin > e.end || e.end > data_size)
    throw std::runtime_error(where + "data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) +
                             "] out of range of the " + std::to_string(data_size) + "-byte data section");
  const auto numel = detail::checked_numel(e.shape);
  const auto bytes = numel ? detail::checked_mul(*numel, e.dtype->itemsize) : std::nullopt;
  if (!bytes) throw std::runtime_error(where + "shape " + detail::shape_string(e.shape) + " overflows the byte count");
  if (*bytes != e.end - e.begin)
    throw std::runtime_error(where + "shape " + detail::shape_string(e.shape) + " x " + e.dtype->name + " needs " +
                             std::to_string(*bytes) + " bytes but data_offsets span " + std::to_string(e.end - e.begin));
  return e;
}

// As the reference format requires: the tensors tile the data section, in offset order, without gaps,
// overlaps or trailing bytes (a file that hides bytes between or after its tensors is refused).
void check_contiguous(const std::string& path, std::vector<Entry>& entries, uint64_t data_size) {
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.begin != b.begin ? a.begin < b.begin : a.end < b.end; });
  uint64_t cursor = 0;
  const Entry* prev = nullptr;
  for (const Entry& e : entries) {
    if (e.begin < cursor)
      throw std::runtime_error(path + ": tensors \"" + prev->name + "\" and \"" + e.name + "\" overlap");
    if (e.begin > cursor)
      throw std::runtime_error(path + ": " + std::to_string(e.begin - cursor) + " bytes before tensor \"" + e.name +
                               "\" belong to no tensor (data_offsets must be contiguous)");
    cursor = e.end;
    prev = &e;
  }
  if (cursor != data_size)
    throw std::runtime_error(path + ": " + std::to_string(data_size - cursor) +
                             " trailing bytes after the last tensor belong to no tensor");
}

torch::Tensor read_tensor(detail::InputFile& file, const Entry& e, uint64_t data_start) {
  const bool is_bool = e.dtype->type == torch::kBool;
  // Bools are read as bytes and normalised: a byte other than 0/1 in a bool tensor is undefined behaviour.
  torch::Tensor t = torch::empty(e.shape, torch::TensorOptions().dtype(is_bool ? torch::kByte : e.dtype->type));
  file.read(data_start + e.begin, t.data_ptr(), e.end - e.begin, "tensor \"" + e.name + "\"");
  return is_bool ? t.ne(0) : t;
}

}  // namespace

SafetensorsFile load_safetensors(const std::string& path) {
  detail::InputFile file(path);
  if (file.size() < 8)
    throw std::runtime_error(path + ": file of " + std::to_string(file.size()) + " bytes is too short for a safetensors header");
  unsigned char len_bytes[8];
  file.read(0, len_bytes, 8, "header length");
  const uint64_t header_len = detail::load_le(len_bytes, 8);
  if (header_len > kSafetensorsMaxHeaderBytes)
    throw std::runtime_error(path + ": header length " + std::to_string(header_len) + " exceeds the limit of " +
                             std::to_string(kSafetensorsMaxHeaderBytes) + " bytes (not a safetensors file?)");
  if (header_len > file.size() - 8)
    throw std::runtime_error(path + ": header length " + std::to_string(header_len) + " exceeds the file size of " +
                             std::to_string(file.size()) + " bytes (truncated file?)");
  const std::string text = file.read_string(8, header_len, "header");
  if (text.empty() || text[0] != '{')
    throw std::runtime_error(path + ": safetensors header must start with '{' (not a safetensors file?)");
  JsonValue header;
  try {
    header = parse_json(text);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": invalid safetensors header: " + e.what());
  }
  if (!header.is_object())
    throw std::runtime_error(path + ": safetensors header must be a JSON object, found " + header.type_name());

  const uint64_t data_start = 8 + header_len;
  const uint64_t data_size = file.size() - data_start;
  SafetensorsFile result;
  std::vector<Entry> entries;
  for (const auto& [name, value] : header.as_object()) {
    if (name == kMetadataKey) result.metadata = parse_metadata(path, value);
    else entries.push_back(parse_entry(path, name, value, data_size));
  }
  check_contiguous(path, entries, data_size);
  for (const Entry& e : entries) result.tensors[e.name] = read_tensor(file, e, data_start);
  return result;
}

}  // namespace mlg_stereo
