#include "board/json_fields.hpp"

#include <cjson/cJSON.h>

#include <cmath>
#include <sstream>

#include "json/json_strict.hpp"

namespace carm::fit::phantom_json {

void fail(const std::string& source, const std::string& what) {
  throw BoardError(source + ": " + what);
}

const cJSON* need(const cJSON* o, const char* key, const std::string& source,
                  const std::string& at) {
  const cJSON* v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!v) fail(source, at + key + ": missing; every file of this format has it (docs/board.md)");
  return v;
}

double num(const cJSON* o, const char* key, const std::string& source, const std::string& at) {
  const cJSON* v = need(o, key, source, at);
  if (!cJSON_IsNumber(v) || !std::isfinite(v->valuedouble))
    fail(source, at + key + ": must be a finite number");
  return v->valuedouble;
}

int whole(const cJSON* o, const char* key, const std::string& source, const std::string& at) {
  const double v = num(o, key, source, at);
  if (v != std::floor(v) || std::abs(v) > 1e9)
    fail(source, at + key + ": " + std::to_string(v) + " is not a whole number below 1e9");
  return int(v);
}

bool boolean(const cJSON* o, const char* key, const std::string& source, const std::string& at) {
  const cJSON* v = need(o, key, source, at);
  if (!cJSON_IsBool(v)) fail(source, at + key + ": must be true or false");
  return cJSON_IsTrue(v);
}

std::string text(const cJSON* o, const char* key, const std::string& source, const std::string& at) {
  const cJSON* v = need(o, key, source, at);
  if (!cJSON_IsString(v)) fail(source, at + key + ": must be a string");
  return v->valuestring;
}

const cJSON* array(const cJSON* o, const char* key, const std::string& source,
                   const std::string& at) {
  const cJSON* v = need(o, key, source, at);
  if (!cJSON_IsArray(v)) fail(source, at + key + ": must be an array");
  return v;
}

const cJSON* object(const cJSON* o, const char* key, const std::string& source,
                    const std::string& at) {
  const cJSON* v = need(o, key, source, at);
  if (!cJSON_IsObject(v)) fail(source, at + key + ": must be an object");
  return v;
}

Eigen::Vector2d vec2(const cJSON* o, const char* key, const std::string& source,
                     const std::string& at) {
  const cJSON* v = need(o, key, source, at);
  if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 2)
    fail(source, at + key + ": must be an array of 2 numbers");
  Eigen::Vector2d out;
  for (int i = 0; i < 2; ++i) {
    const cJSON* e = cJSON_GetArrayItem(v, i);
    if (!cJSON_IsNumber(e) || !std::isfinite(e->valuedouble))
      fail(source, at + key + ": must be an array of 2 finite numbers");
    out[i] = e->valuedouble;
  }
  return out;
}

cJSON* parse_phantom(const std::string& text, const std::string& src, const char* format) {
  // Strict JSON first (json_strict.hpp): trailing text, NaN, -080, duplicate keys are
  // refused by field; cJSON then sees text that means one thing.
  try {
    check_strict_json(text, src, JsonLimits());
  } catch (const JsonError& e) {
    throw BoardError(e.what());
  }
  cJSON* root = cJSON_ParseWithLength(text.data(), text.size());
  if (!root || !cJSON_IsObject(root)) {
    cJSON_Delete(root);
    fail(src, "top level: must be a JSON object");
  }
  try {
    const cJSON* fmt = need(root, "format", src, "");
    if (!cJSON_IsString(fmt) || std::string(fmt->valuestring) != format)
      fail(src, std::string("format: must be \"") + format + "\"");
    if (num(root, "version", src, "") != 1) fail(src, "version: unsupported (this reader knows 1)");
  } catch (...) {
    cJSON_Delete(root);
    throw;
  }
  return root;
}

std::string read_phantom_text(const std::string& path) {
  try {
    return read_json_text(path, JsonLimits());  // a file above the size limit is not read
  } catch (const JsonError& e) {
    throw BoardError(e.what());
  }
}

std::string mm(double v) {
  std::ostringstream o;
  o << v << " mm";
  return o.str();
}

}  // namespace carm::fit::phantom_json
