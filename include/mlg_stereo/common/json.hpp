// A small JSON value, parser and serializer, used for safetensors headers, model configurations and reports.
// Our own rather than nlohmann/json: the libtorch-only build must work on a GPU machine that has PyTorch's
// libtorch and nothing else, and PyTorch's wheels do not ship nlohmann's headers (pytorch issue
// 181565), nor does Debian's libtorch-dev depend on nlohmann-json3-dev. The parser is meant for hostile
// input: nesting depth and size are bounded, and every error names the byte offset where it happened.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace mlg_stereo {

class JsonValue;
using JsonArray = std::vector<JsonValue>;
using JsonObject = std::map<std::string, JsonValue>;  // sorted keys: dumps are deterministic

// Thrown by parse_json; what() reads "JSON parse error at byte N: reason".
class JsonParseError : public std::runtime_error {
 public:
  JsonParseError(size_t offset, const std::string& reason);
  size_t offset() const { return offset_; }

 private:
  size_t offset_;
};

class JsonValue {
 public:
  enum class Type { Null, Bool, Number, String, Array, Object };

  JsonValue() = default;  // null
  JsonValue(std::nullptr_t) {}
  JsonValue(bool b) : type_(Type::Bool), bool_(b) {}
  template <typename T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>, int> = 0>
  JsonValue(T v) : type_(Type::Number), num_(static_cast<double>(v)) {
    // An unsigned value above INT64_MAX stays a (rounded) double rather than wrapping.
    if (std::is_signed_v<T> || static_cast<uint64_t>(v) <= uint64_t(INT64_MAX)) {
      is_int_ = true;
      int_ = static_cast<int64_t>(v);
    }
  }
  template <typename T, std::enable_if_t<std::is_floating_point_v<T>, int> = 0>
  JsonValue(T v) : type_(Type::Number), num_(static_cast<double>(v)) {}
  JsonValue(const char* s) : JsonValue(std::string(s)) {}
  JsonValue(std::string s);
  JsonValue(JsonArray a);
  JsonValue(JsonObject o);

  JsonValue(const JsonValue& other);
  JsonValue(JsonValue&&) noexcept = default;
  JsonValue& operator=(const JsonValue& other);
  JsonValue& operator=(JsonValue&&) noexcept = default;
  ~JsonValue() = default;

  static JsonValue array() { return JsonValue(JsonArray{}); }
  static JsonValue object() { return JsonValue(JsonObject{}); }

  Type type() const { return type_; }
  const char* type_name() const;
  bool is_null() const { return type_ == Type::Null; }
  bool is_bool() const { return type_ == Type::Bool; }
  bool is_number() const { return type_ == Type::Number; }
  // A number written without fraction or exponent that fits int64 (or constructed from an integer).
  bool is_int() const { return type_ == Type::Number && is_int_; }
  bool is_string() const { return type_ == Type::String; }
  bool is_array() const { return type_ == Type::Array; }
  bool is_object() const { return type_ == Type::Object; }

  // Typed access; throws std::runtime_error naming the expected and actual type.
  bool as_bool() const;
  int64_t as_int() const;  // integers only (also a double with an exact integral value)
  double as_number() const;
  const std::string& as_string() const;
  const JsonArray& as_array() const;
  JsonArray& as_array();
  const JsonObject& as_object() const;
  JsonObject& as_object();

  // Object access. at() throws naming the missing key; find() returns nullptr.
  bool contains(const std::string& key) const;
  const JsonValue* find(const std::string& key) const;
  const JsonValue& at(const std::string& key) const;
  JsonValue& operator[](const std::string& key);  // null becomes an empty object
  // Array access. at() throws when out of range; push_back turns null into an empty array.
  const JsonValue& at(size_t index) const;
  void push_back(JsonValue v);
  size_t size() const;  // elements of an array or object, 0 otherwise

  // Config helpers: the value under key, or fallback when the key is absent (wrong type still throws).
  bool bool_or(const std::string& key, bool fallback) const;
  int64_t int_or(const std::string& key, int64_t fallback) const;
  double number_or(const std::string& key, double fallback) const;
  std::string string_or(const std::string& key, const std::string& fallback) const;

  bool operator==(const JsonValue& other) const;
  bool operator!=(const JsonValue& other) const { return !(*this == other); }

 private:
  Type type_ = Type::Null;
  bool bool_ = false;
  bool is_int_ = false;
  int64_t int_ = 0;
  double num_ = 0.0;
  // Heap-held so that a JsonValue stays small and the recursive types are complete where used.
  std::shared_ptr<std::string> str_;
  std::shared_ptr<JsonArray> arr_;
  std::shared_ptr<JsonObject> obj_;

  void expect(Type t) const;
  friend class JsonParser;
};

struct JsonParseOptions {
  size_t max_depth = 128;                  // nested arrays/objects
  size_t max_size = size_t(256) << 20;     // bytes of input
  bool allow_duplicate_keys = false;       // duplicates are rejected: they hide ambiguity in hostile files
};

// Parses one JSON document (whitespace around it allowed, nothing else). Strings must be valid UTF-8.
JsonValue parse_json(std::string_view text, const JsonParseOptions& options = {});
// indent < 0: compact one line; otherwise pretty-printed with that many spaces per level.
// Throws std::runtime_error for NaN or infinite numbers, which JSON cannot represent.
std::string dump_json(const JsonValue& value, int indent = -1);

// File helpers; errors start with the path.
JsonValue load_json_file(const std::string& path, const JsonParseOptions& options = {});
void save_json_file(const std::string& path, const JsonValue& value, int indent = 2);

}  // namespace mlg_stereo
