#include "mlg_stereo/common/json.hpp"

#include "mlg_stereo/common/atomic_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <locale>
#include <sstream>

namespace mlg_stereo {

JsonParseError::JsonParseError(size_t offset, const std::string& reason)
    : std::runtime_error("JSON parse error at byte " + std::to_string(offset) + ": " + reason), offset_(offset) {}

// ---------------------------------------------------------------------------------------------- value

JsonValue::JsonValue(std::string s) : type_(Type::String), str_(std::make_shared<std::string>(std::move(s))) {}
JsonValue::JsonValue(JsonArray a) : type_(Type::Array), arr_(std::make_shared<JsonArray>(std::move(a))) {}
JsonValue::JsonValue(JsonObject o) : type_(Type::Object), obj_(std::make_shared<JsonObject>(std::move(o))) {}

// Copies are deep: a JsonValue behaves like a value, never like a shared reference.
JsonValue::JsonValue(const JsonValue& other)
    : type_(other.type_), bool_(other.bool_), is_int_(other.is_int_), int_(other.int_), num_(other.num_) {
  if (other.str_) str_ = std::make_shared<std::string>(*other.str_);
  if (other.arr_) arr_ = std::make_shared<JsonArray>(*other.arr_);
  if (other.obj_) obj_ = std::make_shared<JsonObject>(*other.obj_);
}

JsonValue& JsonValue::operator=(const JsonValue& other) {
  if (this != &other) {
    JsonValue copy(other);
    *this = std::move(copy);
  }
  return *this;
}

const char* JsonValue::type_name() const {
  switch (type_) {
    case Type::Null: return "null";
    case Type::Bool: return "bool";
    case Type::Number: return "number";
    case Type::String: return "string";
    case Type::Array: return "array";
    case Type::Object: return "object";
  }
  return "?";
}

void JsonValue::expect(Type t) const {
  if (type_ == t) return;
  JsonValue probe;
  probe.type_ = t;
  throw std::runtime_error(std::string("JSON: expected ") + probe.type_name() + ", found " + type_name());
}

bool JsonValue::as_bool() const { expect(Type::Bool); return bool_; }

int64_t JsonValue::as_int() const {
  expect(Type::Number);
  if (is_int_) return int_;
  // 2^63 is exactly representable; anything at or beyond it does not fit.
  if (std::isfinite(num_) && num_ == std::floor(num_) && num_ >= -9223372036854775808.0 &&
      num_ < 9223372036854775808.0)
    return static_cast<int64_t>(num_);
  throw std::runtime_error("JSON: expected an integer, found " + dump_json(*this));
}

double JsonValue::as_number() const { expect(Type::Number); return num_; }
const std::string& JsonValue::as_string() const { expect(Type::String); return *str_; }
const JsonArray& JsonValue::as_array() const { expect(Type::Array); return *arr_; }
JsonArray& JsonValue::as_array() { expect(Type::Array); return *arr_; }
const JsonObject& JsonValue::as_object() const { expect(Type::Object); return *obj_; }
JsonObject& JsonValue::as_object() { expect(Type::Object); return *obj_; }

bool JsonValue::contains(const std::string& key) const { return find(key) != nullptr; }

const JsonValue* JsonValue::find(const std::string& key) const {
  if (type_ != Type::Object) return nullptr;
  auto it = obj_->find(key);
  return it == obj_->end() ? nullptr : &it->second;
}

const JsonValue& JsonValue::at(const std::string& key) const {
  expect(Type::Object);
  const JsonValue* v = find(key);
  if (!v) throw std::runtime_error("JSON: missing key \"" + key + "\"");
  return *v;
}

JsonValue& JsonValue::operator[](const std::string& key) {
  if (type_ == Type::Null) *this = object();
  return as_object()[key];
}

const JsonValue& JsonValue::at(size_t index) const {
  const JsonArray& a = as_array();
  if (index >= a.size())
    throw std::runtime_error("JSON: index " + std::to_string(index) + " out of range (size " +
                             std::to_string(a.size()) + ")");
  return a[index];
}

void JsonValue::push_back(JsonValue v) {
  if (type_ == Type::Null) *this = array();
  as_array().push_back(std::move(v));
}

size_t JsonValue::size() const {
  if (type_ == Type::Array) return arr_->size();
  if (type_ == Type::Object) return obj_->size();
  return 0;
}

bool JsonValue::bool_or(const std::string& key, bool fallback) const {
  const JsonValue* v = find(key);
  return v ? v->as_bool() : fallback;
}
int64_t JsonValue::int_or(const std::string& key, int64_t fallback) const {
  const JsonValue* v = find(key);
  return v ? v->as_int() : fallback;
}
double JsonValue::number_or(const std::string& key, double fallback) const {
  const JsonValue* v = find(key);
  return v ? v->as_number() : fallback;
}
std::string JsonValue::string_or(const std::string& key, const std::string& fallback) const {
  const JsonValue* v = find(key);
  return v ? v->as_string() : fallback;
}

bool JsonValue::operator==(const JsonValue& o) const {
  if (type_ != o.type_) return false;
  switch (type_) {
    case Type::Null: return true;
    case Type::Bool: return bool_ == o.bool_;
    case Type::Number: return (is_int_ && o.is_int_) ? int_ == o.int_ : num_ == o.num_;
    case Type::String: return *str_ == *o.str_;
    case Type::Array: return *arr_ == *o.arr_;
    case Type::Object: return *obj_ == *o.obj_;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------- parser

namespace {

// strtod and printf follow the global locale (a ',' decimal point under some ROS setups); JSON does not.
double parse_double_c_locale(const std::string& text) {
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  double d = 0.0;
  in >> d;
  // On validated text only range errors fail: underflow yields 0 (fine), overflow is reported as infinite.
  if (in.fail() && d != 0.0) return std::numeric_limits<double>::infinity();
  return d;
}

std::string format_double_c_locale(double d) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(17);  // 17 significant digits round-trip every double
  out << d;
  return out.str();
}

}  // namespace

class JsonParser {
 public:
  JsonParser(std::string_view text, const JsonParseOptions& options) : s_(text), opt_(options) {}

  JsonValue parse_document() {
    if (s_.size() > opt_.max_size)
      fail("input of " + std::to_string(s_.size()) + " bytes exceeds the limit of " +
           std::to_string(opt_.max_size));
    skip_ws();
    JsonValue v = parse_value(0);
    skip_ws();
    if (pos_ != s_.size()) fail("unexpected trailing characters");
    return v;
  }

 private:
  std::string_view s_;
  const JsonParseOptions& opt_;
  size_t pos_ = 0;

  [[noreturn]] void fail(const std::string& reason) const { throw JsonParseError(pos_, reason); }
  bool at_end() const { return pos_ >= s_.size(); }
  char peek() const { return at_end() ? '\0' : s_[pos_]; }

  void skip_ws() {
    while (!at_end() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r')) ++pos_;
  }

  void expect_literal(std::string_view word) {
    if (s_.substr(pos_, word.size()) != word) fail("invalid literal");
    pos_ += word.size();
  }

  JsonValue parse_value(size_t depth) {
    if (at_end()) fail("unexpected end of input");
    switch (peek()) {
      case '{': return parse_object(depth + 1);
      case '[': return parse_array(depth + 1);
      case '"': return JsonValue(parse_string());
      case 't': expect_literal("true"); return JsonValue(true);
      case 'f': expect_literal("false"); return JsonValue(false);
      case 'n': expect_literal("null"); return JsonValue();
      default: break;
    }
    if (peek() == '-' || (peek() >= '0' && peek() <= '9')) return parse_number();
    fail(std::string("unexpected character '") + printable(peek()) + "'");
  }

  static std::string printable(char c) {
    if (c >= 0x20 && c < 0x7f) return std::string(1, c);
    char buf[8];
    std::snprintf(buf, sizeof(buf), "\\x%02x", static_cast<unsigned char>(c));
    return buf;
  }

  void check_depth(size_t depth) {
    if (depth > opt_.max_depth) fail("nesting deeper than " + std::to_string(opt_.max_depth));
  }

  JsonValue parse_array(size_t depth) {
    check_depth(depth);
    ++pos_;  // '['
    JsonArray items;
    skip_ws();
    if (peek() == ']') { ++pos_; return JsonValue(std::move(items)); }
    for (;;) {
      skip_ws();
      items.push_back(parse_value(depth));
      skip_ws();
      if (peek() == ',') { ++pos_; continue; }
      if (peek() == ']') { ++pos_; return JsonValue(std::move(items)); }
      fail(at_end() ? "unterminated array" : "expected ',' or ']'");
    }
  }

  JsonValue parse_object(size_t depth) {
    check_depth(depth);
    ++pos_;  // '{'
    JsonObject members;
    skip_ws();
    if (peek() == '}') { ++pos_; return JsonValue(std::move(members)); }
    for (;;) {
      skip_ws();
      if (peek() != '"') fail(at_end() ? "unterminated object" : "expected a string key");
      const size_t key_pos = pos_;
      std::string key = parse_string();
      skip_ws();
      if (peek() != ':') fail("expected ':'");
      ++pos_;
      skip_ws();
      JsonValue value = parse_value(depth);
      if (members.count(key) && !opt_.allow_duplicate_keys)
        throw JsonParseError(key_pos, "duplicate key \"" + key + "\"");
      members[std::move(key)] = std::move(value);
      skip_ws();
      if (peek() == ',') { ++pos_; continue; }
      if (peek() == '}') { ++pos_; return JsonValue(std::move(members)); }
      fail(at_end() ? "unterminated object" : "expected ',' or '}'");
    }
  }

  unsigned hex4() {
    if (s_.size() - pos_ < 4) fail("truncated \\u escape");
    unsigned v = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = s_[pos_++];
      v <<= 4;
      if (c >= '0' && c <= '9') v |= unsigned(c - '0');
      else if (c >= 'a' && c <= 'f') v |= unsigned(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F') v |= unsigned(c - 'A' + 10);
      else { --pos_; fail("invalid hex digit in \\u escape"); }
    }
    return v;
  }

  static void append_utf8(std::string& out, unsigned cp) {
    if (cp < 0x80) {
      out += char(cp);
    } else if (cp < 0x800) {
      out += char(0xC0 | (cp >> 6));
      out += char(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += char(0xE0 | (cp >> 12));
      out += char(0x80 | ((cp >> 6) & 0x3F));
      out += char(0x80 | (cp & 0x3F));
    } else {
      out += char(0xF0 | (cp >> 18));
      out += char(0x80 | ((cp >> 12) & 0x3F));
      out += char(0x80 | ((cp >> 6) & 0x3F));
      out += char(0x80 | (cp & 0x3F));
    }
  }

  unsigned parse_unicode_escape() {
    const unsigned hi = hex4();
    if (hi >= 0xDC00 && hi <= 0xDFFF) fail("unpaired low surrogate");
    if (hi < 0xD800 || hi > 0xDBFF) return hi;
    if (s_.substr(pos_, 2) != "\\u") fail("unpaired high surrogate");
    pos_ += 2;
    const unsigned lo = hex4();
    if (lo < 0xDC00 || lo > 0xDFFF) fail("invalid low surrogate");
    return 0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00);
  }

  void parse_escape(std::string& out) {
    if (at_end()) fail("unterminated string");
    const char c = s_[pos_++];
    switch (c) {
      case '"': out += '"'; break;
      case '\\': out += '\\'; break;
      case '/': out += '/'; break;
      case 'b': out += '\b'; break;
      case 'f': out += '\f'; break;
      case 'n': out += '\n'; break;
      case 'r': out += '\r'; break;
      case 't': out += '\t'; break;
      case 'u': append_utf8(out, parse_unicode_escape()); break;
      default: --pos_; fail("invalid escape character");
    }
  }

  // Length of the UTF-8 sequence starting at pos_, or 0 when it is malformed (overlong, surrogate, > U+10FFFF).
  size_t utf8_length() const {
    const auto b = [&](size_t i) { return static_cast<unsigned char>(s_[pos_ + i]); };
    const unsigned char c = b(0);
    size_t n = 0;
    unsigned cp = 0;
    if (c >= 0xC2 && c <= 0xDF) { n = 2; cp = c & 0x1F; }
    else if (c >= 0xE0 && c <= 0xEF) { n = 3; cp = c & 0x0F; }
    else if (c >= 0xF0 && c <= 0xF4) { n = 4; cp = c & 0x07; }
    else return 0;
    if (s_.size() - pos_ < n) return 0;
    for (size_t i = 1; i < n; ++i) {
      if ((b(i) & 0xC0) != 0x80) return 0;
      cp = (cp << 6) | (b(i) & 0x3F);
    }
    if ((n == 3 && (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF))) || (n == 4 && (cp < 0x10000 || cp > 0x10FFFF)))
      return 0;
    return n;
  }

  std::string parse_string() {
    ++pos_;  // opening quote
    std::string out;
    for (;;) {
      if (at_end()) fail("unterminated string");
      const unsigned char c = static_cast<unsigned char>(s_[pos_]);
      if (c == '"') { ++pos_; return out; }
      if (c == '\\') { ++pos_; parse_escape(out); continue; }
      if (c < 0x20) fail("control character in string");
      if (c < 0x80) { out += char(c); ++pos_; continue; }
      const size_t n = utf8_length();
      if (n == 0) fail("invalid UTF-8 in string");
      out.append(s_.data() + pos_, n);
      pos_ += n;
    }
  }

  size_t skip_digits() {
    const size_t start = pos_;
    while (!at_end() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
    return pos_ - start;
  }

  JsonValue parse_number() {
    const size_t start = pos_;
    if (peek() == '-') ++pos_;
    if (peek() == '0') {
      ++pos_;
      if (peek() >= '0' && peek() <= '9') fail("leading zeros are not allowed");
    } else if (skip_digits() == 0) {
      fail("expected a digit");
    }
    bool integral = true;
    if (peek() == '.') {
      ++pos_;
      integral = false;
      if (skip_digits() == 0) fail("expected a digit after '.'");
    }
    if (peek() == 'e' || peek() == 'E') {
      ++pos_;
      integral = false;
      if (peek() == '+' || peek() == '-') ++pos_;
      if (skip_digits() == 0) fail("expected a digit in the exponent");
    }
    const std::string text(s_.substr(start, pos_ - start));
    JsonValue v(parse_double_c_locale(text));
    if (!std::isfinite(v.num_)) throw JsonParseError(start, "number out of range");
    if (integral) {
      errno = 0;
      const long long i = std::strtoll(text.c_str(), nullptr, 10);
      if (errno == 0) {
        v.is_int_ = true;
        v.int_ = static_cast<int64_t>(i);
      }
    }
    return v;
  }
};

JsonValue parse_json(std::string_view text, const JsonParseOptions& options) {
  return JsonParser(text, options).parse_document();
}

// ---------------------------------------------------------------------------------------------- writer

namespace {

void dump_string(std::string& out, const std::string& s) {
  out += '"';
  for (const char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  out += '"';
}

void dump_number(std::string& out, const JsonValue& v) {
  if (v.is_int()) {
    out += std::to_string(v.as_int());
    return;
  }
  const double d = v.as_number();
  if (!std::isfinite(d)) throw std::runtime_error("JSON: cannot serialize a NaN or infinite number");
  std::string text = format_double_c_locale(d);
  // Keep it a number that re-parses as non-integral, so the type survives a round trip.
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  out += text;
}

void newline(std::string& out, int indent, int level) {
  if (indent < 0) return;
  out += '\n';
  out.append(size_t(indent) * size_t(level), ' ');
}

void dump_value(std::string& out, const JsonValue& v, int indent, int level) {
  switch (v.type()) {
    case JsonValue::Type::Null: out += "null"; return;
    case JsonValue::Type::Bool: out += v.as_bool() ? "true" : "false"; return;
    case JsonValue::Type::Number: dump_number(out, v); return;
    case JsonValue::Type::String: dump_string(out, v.as_string()); return;
    case JsonValue::Type::Array: {
      const JsonArray& a = v.as_array();
      out += '[';
      for (size_t i = 0; i < a.size(); ++i) {
        if (i) out += ',';
        newline(out, indent, level + 1);
        dump_value(out, a[i], indent, level + 1);
      }
      if (!a.empty()) newline(out, indent, level);
      out += ']';
      return;
    }
    case JsonValue::Type::Object: {
      const JsonObject& o = v.as_object();
      out += '{';
      bool first = true;
      for (const auto& [key, value] : o) {
        if (!first) out += ',';
        first = false;
        newline(out, indent, level + 1);
        dump_string(out, key);
        out += indent < 0 ? ":" : ": ";
        dump_value(out, value, indent, level + 1);
      }
      if (!o.empty()) newline(out, indent, level);
      out += '}';
      return;
    }
  }
}

}  // namespace

std::string dump_json(const JsonValue& value, int indent) {
  std::string out;
  dump_value(out, value, indent, 0);
  return out;
}

JsonValue load_json_file(const std::string& path, const JsonParseOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open JSON file");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw std::runtime_error(path + ": cannot read JSON file");
  if (static_cast<uint64_t>(size) > options.max_size)
    throw std::runtime_error(path + ": JSON file of " + std::to_string(size) + " bytes exceeds the limit of " +
                             std::to_string(options.max_size));
  std::string text(static_cast<size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(text.data(), size)) throw std::runtime_error(path + ": cannot read JSON file");
  try {
    return parse_json(text, options);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

void save_json_file(const std::string& path, const JsonValue& value, int indent) {
  write_file_atomically(path, dump_json(value, indent) + "\n");
}

}  // namespace mlg_stereo
