// Small cJSON helpers shared by the JSON writers (the blob's twin, carm-fit's report, the
// truth file, the dataset's hand-laid writer) and the dataset reader: an owning tree, exact
// numbers, string literals, arrays built from a range, and printing. Header-only so that
// carm_util itself needs no cJSON; include it only where cjson is linked.
#pragma once

#include <cjson/cJSON.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "util/decimals.hpp"  // exact_text

namespace carm::fit::json {

struct TreeDeleter {
  void operator()(cJSON* item) const { cJSON_Delete(item); }
};
using Tree = std::unique_ptr<cJSON, TreeDeleter>;

inline Tree new_object() {
  return Tree(cJSON_CreateObject());
}

// A number as raw %.17g text: cJSON would print 15 digits where they come back "close
// enough", and the blob's twin and the truth file must be exact. Non-finite: null.
inline cJSON* exact_number(double v) {
  if (!std::isfinite(v)) return cJSON_CreateNull();
  return cJSON_CreateRaw(carm::fit::exact_text(v).c_str());
}

// `s` as a JSON string literal, quotes included, escaped as cJSON escapes every string of
// every other carm JSON file ("\"", "\\", \b \f \n \r \t, other bytes below 0x20 as
// \u00xx; UTF-8 as it is), for a writer that lays out its own text. Text up to a NUL.
inline std::string string_literal(const std::string& s) {
  const Tree item(cJSON_CreateString(s.c_str()));
  std::unique_ptr<char, decltype(&cJSON_free)> text(
      item ? cJSON_PrintUnformatted(item.get()) : nullptr, &cJSON_free);
  if (!text) throw std::runtime_error("out of memory writing a JSON string");
  return text.get();
}

inline void add_exact(cJSON* object, const char* key, double v) {
  cJSON_AddItemToObject(object, key, exact_number(v));
}

// A 64-bit count or seed: JSON numbers are exact only below 2^53, so larger ones go out as
// decimal text.
inline void add_uint64(cJSON* object, const char* key, std::uint64_t v) {
  if (v < (std::uint64_t{1} << 53))
    add_exact(object, key, static_cast<double>(v));
  else
    cJSON_AddStringToObject(object, key, std::to_string(v).c_str());
}

// v[0 .. n) as an array of exact numbers.
inline cJSON* exact_array(const double* v, int n) {
  cJSON* a = cJSON_CreateArray();
  for (int i = 0; i < n; ++i) cJSON_AddItemToArray(a, exact_number(v[i]));
  return a;
}

// An array under `key` holding make(item) for every item of `items`; returns the array.
template <class Items, class Make>
cJSON* add_array(cJSON* parent, const char* key, const Items& items, Make make) {
  cJSON* array = cJSON_AddArrayToObject(parent, key);
  for (const auto& item : items) cJSON_AddItemToArray(array, make(item));
  return array;
}

// An array under `key` of one object per item, each filled by fill(object, item): the shape
// of every table in the report.
template <class Items, class Fill>
cJSON* add_object_array(cJSON* parent, const char* key, const Items& items, Fill fill) {
  return add_array(parent, key, items, [&fill](const auto& item) {
    cJSON* object = cJSON_CreateObject();
    fill(object, item);
    return object;
  });
}

// An array under `key` of the strings (warnings, notes).
template <class Strings>
cJSON* add_string_array(cJSON* parent, const char* key, const Strings& strings) {
  return add_array(parent, key, strings,
                   [](const std::string& s) { return cJSON_CreateString(s.c_str()); });
}

// cJSON_Print's text plus a final newline, as every carm JSON file ends. cJSON returns
// nothing only when out of memory: std::runtime_error(`out_of_memory_message`).
inline std::string print(const cJSON* root, const char* out_of_memory_message) {
  std::unique_ptr<char, decltype(&cJSON_free)> text(cJSON_Print(root), &cJSON_free);
  if (!text) throw std::runtime_error(out_of_memory_message);
  std::string out(text.get());
  out.push_back('\n');
  return out;
}

}  // namespace carm::fit::json
