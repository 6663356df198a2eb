// Strict JSON (RFC 8259) for every input file carm reads: a validator that names the field
// of anything wrong as a JSON path ("views[3].alpha_deg"), with size and depth limits, so
// that cJSON (which accepts trailing garbage, two documents back to back, -080, and keeps
// only the first of two equal keys) only ever sees text that means one thing.
// docs/dataset-format.md, "Strict JSON", lists the rules and the limits.
#pragma once

#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "util/json_write.hpp"
#include "util/utf8.hpp"  // valid_utf8: for strings that did not come through check_strict_json

namespace carm::fit {

// The limits a reader imposes; each is refused by name. The defaults suit a small config
// file (truth, board); the dataset reader passes its own (dataset.hpp).
struct JsonLimits {
  std::size_t max_file_bytes = 16u << 20;  // the whole text
  std::size_t max_string_bytes = 4096;     // one string or key, bytes of UTF-8 after unescaping
  int max_depth = 32;                      // nested arrays and objects
};

// Not strict JSON, or above a limit. what() is one line:
//   "FILE: line L, column C: PATH: what is wrong; what to do"
// (line and column count from 1; the column in bytes). PATH is "top level" outside any
// value, else the JSON path of the offending value or key.
struct JsonError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Throws JsonError on anything that is not strict RFC 8259 JSON: trailing text after the
// value, a second value, leading zeros (-080), NaN / Infinity / nan literals, a number that
// overflows to infinity, invalid UTF-8 (overlong, surrogates, above U+10FFFF), raw control
// characters in strings, bad escapes, unpaired \u surrogates, \u0000 (cJSON would cut the
// string there), a byte-order mark, a key given twice in one object, and any limit.
void check_strict_json(std::string_view text, const std::string& file, const JsonLimits& limits);

// A byte range [begin, end) of the text.
struct JsonSpan {
  std::size_t begin = 0, end = 0;
};
// Asked for every key of every object: `object_path` is the object's JSON path ("" for
// the top level, "views[2]"), `key` the key. false: the value is not used by the caller.
using JsonKeepKey = std::function<bool(const std::string& object_path, std::string_view key)>;

// check_strict_json, also returning the spans of the values whose key `keep` refused, in
// text order, so the caller can blank them before parsing (blank_json_spans): the values
// are still checked, but never copied into a tree.
std::vector<JsonSpan> check_strict_json(std::string_view text, const std::string& file,
                                        const JsonLimits& limits, const JsonKeepKey& keep);
// Replaces each span by `null` and spaces (same length, so line and column numbers of later
// errors do not move). The spans must come from check_strict_json on this text.
void blank_json_spans(std::string& text, const std::vector<JsonSpan>& spans);

// check_strict_json, then cJSON's parse of the same text. Throws JsonError.
json::Tree parse_strict_json(std::string_view text, const std::string& file,
                             const JsonLimits& limits);

// The bytes of `path`, refusing a file above limits.max_file_bytes before reading it
// (and one that grows past it while being read). Throws JsonError "PATH: ...".
std::string read_json_text(const std::string& path, const JsonLimits& limits);

}  // namespace carm::fit
