// check_strict_json: every kind of non-strict text is refused with the file, line, column
// and the JSON path of the field; strict text passes; limits are refused by name; blanked
// spans keep the rest of the text parseable with its line numbers.
#include "json/json_strict.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>

namespace carm::fit {
namespace {

// The message check_strict_json throws for `text`, or "" when it passes.
std::string error_of(const std::string& text, const JsonLimits& lim = {}) {
  try {
    check_strict_json(text, "f.json", lim);
  } catch (const JsonError& e) {
    return e.what();
  }
  return "";
}

// Each text is refused with a message holding its phrase.
void expect_refused(std::initializer_list<std::pair<std::string, const char*>> cases) {
  for (const auto& [text, phrase] : cases)
    EXPECT_NE(error_of(text).find(phrase), std::string::npos) << text << " -> " << error_of(text);
}

TEST(JsonStrict, AcceptsStrictJson) {
  EXPECT_EQ(error_of(R"({"a": [1, -0, 0.5, -1.5e-3, 2E+10, true, false, null, "x\u00e9\n"]})"), "");
  EXPECT_EQ(error_of(" [] "), "");
  EXPECT_EQ(error_of("\"caf\xC3\xA9 \xF0\x9F\x98\x80\""), "");
  EXPECT_EQ(error_of(R"("\ud83d\ude00")"), "");
  EXPECT_EQ(error_of("1e-400"), "");                          // underflows to 0: finite, allowed
  EXPECT_EQ(error_of("{\"a\": {}, \"b\": {\"a\": 1}}"), "");  // equal keys in different objects
}

TEST(JsonStrict, TrailingGarbageAndSecondValue) {
  EXPECT_EQ(error_of("{\"a\": 1} x"),
            "f.json: line 1, column 10: top level: unexpected text "
            "after the JSON value; remove it");
  EXPECT_EQ(error_of("{\"a\": 1}\n{\"a\": 2}"),
            "f.json: line 2, column 1: top level: a second JSON value after the first; a file "
            "holds one");
}

TEST(JsonStrict, LeadingZeroNamesTheField) {
  EXPECT_EQ(error_of("{\"views\": [{\"alpha_deg\": 1}, {\"alpha_deg\": -080}]}"),
            "f.json: line 1, column 44: views[1].alpha_deg: number -080 has a leading zero "
            "(JSON forbids them); write it without");
  EXPECT_NE(error_of("[00]").find("leading zero"), std::string::npos);
}

TEST(JsonStrict, NanAndInfinityNameTheField) {
  for (const char* lit : {"NaN", "nan", "Infinity", "-Infinity", "inf", "-nan"}) {
    const std::string e = error_of(std::string("{\"image\": {\"pixel_spacing_mm\": ") + lit + "}}");
    EXPECT_NE(e.find("image.pixel_spacing_mm: "), std::string::npos) << lit << ": " << e;
    EXPECT_NE(e.find("JSON has no NaN or infinity"), std::string::npos) << lit << ": " << e;
  }
}

TEST(JsonStrict, OverflowToInfinity) {
  const std::string e = error_of("{\"views\": [{\"sid_mm\": 1e999}]}");
  EXPECT_NE(e.find("views[0].sid_mm: number 1e999 overflows a double to infinity"),
            std::string::npos)
      << e;
  EXPECT_NE(error_of("[-1e400]").find("overflows"), std::string::npos);
}

TEST(JsonStrict, MalformedNumbers) {
  expect_refused({{"[+1]", "may not start with '+'"},
                  {"[.5]", "digit before '.'"},
                  {"[1.]", "digit after '.'"},
                  {"[1e]", "exponent"},
                  {"[-]", "followed by a digit"},
                  {"[0x10]", "not a number: 0x10"}});
}

TEST(JsonStrict, InvalidUtf8) {
  for (const char* bad : {"\"\xC3\"", "\"\xC0\xAF\"", "\"\xED\xA0\x80\"", "\"\xF4\x90\x80\x80\"",
                          "\"\xFF\"", "\"\x80\""}) {
    const std::string e = error_of(std::string("{\"device\": ") + bad + "}");
    EXPECT_NE(e.find("device: invalid UTF-8"), std::string::npos) << e;
  }
}

TEST(JsonStrict, ControlCharactersAndEscapes) {
  expect_refused({{"{\"device\": \"a\tb\"}", "device: control character"},
                  {R"({"d": "\x"})", "d: invalid escape"},
                  {R"({"d": "\u12"})", "four hex digits"},
                  {R"({"d": "\ud800"})", "unpaired high surrogate"},
                  {R"({"d": "\udc00"})", "unpaired low surrogate"},
                  {R"({"d": "a\u0000b"})", "\\u0000"}});
}

TEST(JsonStrict, DuplicateKeys) {
  EXPECT_EQ(error_of("{\"image\": {\"width\": 1,\n \"width\": 2}}"),
            "f.json: line 2, column 2: image.width: key given twice in one object; keep one");
}

TEST(JsonStrict, StructureErrors) {
  expect_refused({{"", "empty file"},
                  {"{\"a\": 1,}", "a comma before '}'"},
                  {"[1,]", "a comma before ']'"},
                  {"{a: 1}", "expected a key in double quotes"},
                  {"{\"a\": [1, 2", "ends inside an array"},
                  {"{\"a\": \"x", "ends inside a string"},
                  {"[tru]", "unexpected word 'tru'"},
                  {"\xEF\xBB\xBF{}", "byte-order mark"},
                  {"// c\n{}", "unexpected character '/'"}});
}

TEST(JsonStrict, LimitsAreRefusedByName) {
  JsonLimits lim;
  lim.max_string_bytes = 8;
  EXPECT_EQ(error_of("{\"a\": \"12345678\"}", lim), "");
  EXPECT_EQ(error_of("{\"a\": [\"123456789\"]}", lim),
            "f.json: line 1, column 8: a[0]: string longer than 8 bytes (max_string_bytes); "
            "shorten it");
  EXPECT_NE(error_of("{\"123456789\": 1}", lim).find("key longer than 8"), std::string::npos);
  lim = {};
  lim.max_depth = 3;
  EXPECT_EQ(error_of("[[[1]]]", lim), "");
  EXPECT_NE(error_of("[[[[1]]]]", lim).find("nested deeper than 3 arrays and objects (max_depth)"),
            std::string::npos);
  lim = {};
  lim.max_file_bytes = 4;
  EXPECT_NE(error_of("[1, 2]", lim).find("above the limit of 4 bytes (max_file_bytes)"),
            std::string::npos);
}

TEST(JsonStrict, PathsQuoteOddKeys) {
  EXPECT_NE(error_of("{\"a b\": [NaN]}").find("[\"a b\"][0]: "), std::string::npos);
}

TEST(JsonStrict, BlankedSpansAreNotParsedAndKeepLines) {
  std::string text = "{\"keep\": [1, 2],\n \"drop\": [[1, 2], {\"x\": \"y\"},\n 3],\n \"k2\": 5}";
  const auto spans = check_strict_json(
      text, "f.json", {},
      [](const std::string& obj, std::string_view key) { return !(obj.empty() && key == "drop"); });
  ASSERT_EQ(spans.size(), 1u);
  blank_json_spans(text, spans);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 3);
  json::Tree t = parse_strict_json(text, "f.json", {});
  ASSERT_TRUE(t);
  EXPECT_TRUE(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(t.get(), "drop")));
  EXPECT_EQ(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(t.get(), "keep")), 2);
  EXPECT_EQ(cJSON_GetObjectItemCaseSensitive(t.get(), "k2")->valuedouble, 5);
}

TEST(JsonStrict, SkippedValuesAreStillChecked) {
  const std::string text = "{\"drop\": [1, NaN]}";
  try {
    check_strict_json(text, "f.json", {},
                      [](const std::string&, std::string_view) { return false; });
    FAIL() << "NaN in a skipped value passed";
  } catch (const JsonError& e) {
    EXPECT_NE(std::string(e.what()).find("drop[1]: NaN"), std::string::npos) << e.what();
  }
}

TEST(JsonStrict, NestedSkippedValuesGiveOneSpan) {
  std::string text = "{\"drop\": {\"inner\": [1], \"more\": {\"x\": 2}}, \"k\": 1}";
  const auto spans =
      check_strict_json(text, "f.json", {}, [](const std::string& obj, std::string_view) {
        return !obj.empty();  // drop every top-level key's value; keep everything below
      });
  ASSERT_EQ(spans.size(), 2u);
  blank_json_spans(text, spans);
  EXPECT_EQ(text.find("inner"), std::string::npos) << text;
  EXPECT_NO_THROW(check_strict_json(text, "f.json", {}));
}

TEST(JsonStrict, ValidUtf8) {
  EXPECT_TRUE(valid_utf8(""));
  EXPECT_TRUE(valid_utf8("caf\xC3\xA9 \xF0\x9F\x98\x80"));
  EXPECT_FALSE(valid_utf8("\xC3"));
  EXPECT_FALSE(valid_utf8("\xED\xA0\x80"));      // a surrogate
  EXPECT_FALSE(valid_utf8("\xC0\xAF"));          // overlong '/'
  EXPECT_FALSE(valid_utf8("\xF4\x90\x80\x80"));  // above U+10FFFF
}

TEST(JsonStrict, ReadJsonTextRefusesABigFileBeforeReading) {
  const std::string path = ::testing::TempDir() + "json_strict_big_" + std::to_string(::getpid());
  {
    std::ofstream(path) << "[1, 2, 3]";
  }
  JsonLimits lim;
  EXPECT_EQ(read_json_text(path, lim), "[1, 2, 3]");
  lim.max_file_bytes = 8;
  try {
    read_json_text(path, lim);
    FAIL() << "a 9-byte file passed an 8-byte limit";
  } catch (const JsonError& e) {
    EXPECT_EQ(std::string(e.what()), path +
                                         ": file is 9 bytes, above the limit of 8 bytes "
                                         "(max_file_bytes); is this the right file?");
  }
  std::remove(path.c_str());
  EXPECT_THROW(read_json_text(path, lim), JsonError);
}

}  // namespace
}  // namespace carm::fit
