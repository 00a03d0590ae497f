#include <cmath>
#include <limits>

#include "mlg_stereo/common/json.hpp"
#include "checkpoint_builders.hpp"

namespace mlg_stereo {
namespace {

size_t error_offset(const std::string& text) {
  try {
    parse_json(text);
  } catch (const JsonParseError& e) {
    return e.offset();
  }
  ADD_FAILURE() << "no error for: " << text;
  return 0;
}

TEST(Json, ParsesAllTypes) {
  const JsonValue v = parse_json(R"( {"a": [1, -2.5, 3e2, true, false, null], "b": {"c": "d"}, "e": ""} )");
  ASSERT_TRUE(v.is_object());
  const JsonValue& a = v.at("a");
  ASSERT_EQ(a.size(), 6u);
  EXPECT_TRUE(a.at(0).is_int());
  EXPECT_EQ(a.at(0).as_int(), 1);
  EXPECT_FALSE(a.at(1).is_int());
  EXPECT_DOUBLE_EQ(a.at(1).as_number(), -2.5);
  EXPECT_FALSE(a.at(2).is_int());
  EXPECT_EQ(a.at(2).as_int(), 300);  // an integral double converts
  EXPECT_TRUE(a.at(3).as_bool());
  EXPECT_FALSE(a.at(4).as_bool());
  EXPECT_TRUE(a.at(5).is_null());
  EXPECT_EQ(v.at("b").at("c").as_string(), "d");
  EXPECT_EQ(v.at("e").as_string(), "");
}

TEST(Json, IntegersAreExact) {
  const JsonValue v = parse_json("[9223372036854775807, -9223372036854775808, 9223372036854775808]");
  EXPECT_EQ(v.at(0).as_int(), std::numeric_limits<int64_t>::max());
  EXPECT_EQ(v.at(1).as_int(), std::numeric_limits<int64_t>::min());
  EXPECT_FALSE(v.at(2).is_int());  // beyond int64: kept as a double, as_int refuses
  EXPECT_THROW(v.at(2).as_int(), std::runtime_error);
  EXPECT_EQ(parse_json("1e-400").as_number(), 0.0);  // underflow is zero, not an error
  EXPECT_EQ(parse_json("-0.0").as_number(), 0.0);
}

TEST(Json, StringEscapesAndUnicode) {
  const JsonValue v = parse_json(R"(["a\"b\\c\/d\n\t\r\b\f", "\u00e9\u4e2d", "\ud83d\ude00", "caf\u00E9 ok"])");
  EXPECT_EQ(v.at(0).as_string(), "a\"b\\c/d\n\t\r\b\f");
  EXPECT_EQ(v.at(1).as_string(), "\xc3\xa9\xe4\xb8\xad");
  EXPECT_EQ(v.at(2).as_string(), "\xf0\x9f\x98\x80");
  EXPECT_EQ(parse_json("\"\xc3\xa9\"").as_string(), "\xc3\xa9");  // raw UTF-8 passes through
}

TEST(Json, RoundTripCompactAndPretty) {
  JsonValue v;
  v["name"] = "mlg \"stereo\"\n";
  v["dim"] = 384;
  v["size_t"] = size_t(7);
  v["scale"] = 0.1;
  v["tiny"] = 1e-300;
  v["whole"] = 2.0;
  v["flag"] = true;
  v["none"] = nullptr;
  v["list"].push_back(1);
  v["list"].push_back(JsonValue::object());
  v["list"].push_back(JsonValue::array());
  v["ctrl"] = std::string("\x01", 1);
  for (int indent : {-1, 0, 2}) {
    const std::string text = dump_json(v, indent);
    const JsonValue back = parse_json(text);
    EXPECT_EQ(back, v) << text;
    EXPECT_FALSE(back.at("whole").is_int()) << "2.0 must stay a double: " << text;
    EXPECT_EQ(back.at("scale").as_number(), 0.1);
  }
  EXPECT_EQ(dump_json(parse_json(R"({"b":1,"a":[true,null]})")), R"({"a":[true,null],"b":1})");
}

TEST(Json, CopiesAreDeep) {
  JsonValue a;
  a["x"] = 1;
  JsonValue b = a;
  b["x"] = 2;
  EXPECT_EQ(a.at("x").as_int(), 1);
}

TEST(Json, ErrorsNameTheByteOffset) {
  EXPECT_EQ(error_offset("{\"a\": tru}"), 6u);
  EXPECT_EQ(error_offset("[1, 2,]"), 6u);
  EXPECT_EQ(error_offset("[1 2]"), 3u);
  EXPECT_EQ(error_offset("{\"a\" 1}"), 5u);
  EXPECT_EQ(error_offset("{1: 2}"), 1u);
  EXPECT_EQ(error_offset("\"abc"), 4u);
  EXPECT_EQ(error_offset("[1] x"), 4u);
  EXPECT_EQ(error_offset("01"), 1u);
  EXPECT_EQ(error_offset("1."), 2u);
  EXPECT_EQ(error_offset("-"), 1u);
  EXPECT_EQ(error_offset(""), 0u);
  EXPECT_EQ(error_offset("\"a\x01\""), 2u);
  EXPECT_EQ(error_offset("\"\\x\""), 2u);
  EXPECT_EQ(error_offset("\"\\u12g4\""), 5u);
  EXPECT_EQ(error_offset("\"\\ud800\""), 7u);
  EXPECT_EQ(error_offset("\"\xff\""), 1u);
  EXPECT_EQ(error_offset("\"\xc0\x80\""), 1u);  // overlong encoding
  EXPECT_EQ(error_offset("1e999"), 0u);
  EXPECT_EQ(error_offset("NaN"), 0u);
  const std::string msg = test::error_of([] { parse_json("[true, fals]"); });
  EXPECT_NE(msg.find("JSON parse error at byte 7"), std::string::npos) << msg;
}

TEST(Json, DuplicateKeysAreRejected) {
  EXPECT_EQ(error_offset("{\"a\": 1, \"a\": 2}"), 9u);
  JsonParseOptions lenient;
  lenient.allow_duplicate_keys = true;
  EXPECT_EQ(parse_json("{\"a\": 1, \"a\": 2}", lenient).at("a").as_int(), 2);
}

TEST(Json, NestingDepthIsBounded) {
  const std::string deep = std::string(200000, '[') + std::string(200000, ']');
  const std::string msg = test::error_of([&] { parse_json(deep); });
  EXPECT_NE(msg.find("nesting deeper than 128"), std::string::npos) << msg;
  JsonParseOptions opts;
  opts.max_depth = 3;
  EXPECT_NO_THROW(parse_json("[[[1]]]", opts));
  EXPECT_THROW(parse_json("[[[[1]]]]", opts), JsonParseError);
}

TEST(Json, SizeIsBounded) {
  JsonParseOptions opts;
  opts.max_size = 4;
  EXPECT_THROW(parse_json("[1, 2]", opts), JsonParseError);
}

TEST(Json, TypeErrorsAreClear) {
  const JsonValue v = parse_json(R"({"n": 1.5, "s": "x"})");
  const std::string msg = test::error_of([&] { v.at("s").as_int(); });
  EXPECT_NE(msg.find("expected number, found string"), std::string::npos) << msg;
  EXPECT_NE(test::error_of([&] { v.at("missing"); }).find("missing key \"missing\""), std::string::npos);
  EXPECT_THROW(v.at("n").as_int(), std::runtime_error);
  EXPECT_THROW(v.at(size_t(0)), std::runtime_error);
}

TEST(Json, ConfigHelpers) {
  const JsonValue v = parse_json(R"({"iters": 12, "scale": 0.5, "name": "s", "on": true})");
  EXPECT_EQ(v.int_or("iters", 32), 12);
  EXPECT_EQ(v.int_or("absent", 32), 32);
  EXPECT_DOUBLE_EQ(v.number_or("scale", 1.0), 0.5);
  EXPECT_DOUBLE_EQ(v.number_or("iters", 1.0), 12.0);
  EXPECT_EQ(v.string_or("name", "x"), "s");
  EXPECT_TRUE(v.bool_or("on", false));
  EXPECT_THROW(v.int_or("name", 0), std::runtime_error);
}

TEST(Json, NonFiniteNumbersCannotBeDumped) {
  EXPECT_THROW(dump_json(JsonValue(std::nan(""))), std::runtime_error);
  EXPECT_THROW(dump_json(JsonValue(std::numeric_limits<double>::infinity())), std::runtime_error);
}

TEST(Json, FilesRoundTripAndErrorsNameThePath) {
  const std::string path = test::temp_path("config.json");
  JsonValue v;
  v["a"] = 1;
  save_json_file(path, v);
  EXPECT_EQ(load_json_file(path), v);
  test::write_file(path, "{\"a\": }");
  test::expect_error([&] { load_json_file(path); }, path, {"at byte 6"});
  test::expect_error([&] { load_json_file(path + ".missing"); }, path + ".missing", {"cannot open"});
}

}  // namespace
}  // namespace mlg_stereo
