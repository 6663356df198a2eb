// Reading a phantom file's fields (cJSON after check_strict_json): each helper refuses a
// missing or mistyped field with a one-line BoardError "FILE: PATH.KEY: what is wrong", the
// path given by the caller as a prefix ("grid.", "beads[3]."). Shared by the wire board
// (board.cpp) and the bead phantoms (beads.cpp).
#pragma once

#include <Eigen/Core>
#include <string>

#include "board/board.hpp"

struct cJSON;

namespace carm::fit::phantom_json {

[[noreturn]] void fail(const std::string& source, const std::string& what);

const cJSON* need(const cJSON* o, const char* key, const std::string& source, const std::string& at);
double num(const cJSON* o, const char* key, const std::string& source, const std::string& at);
// A count or an id: a whole number that fits an int (cJSON would truncate 27.5 to 27).
int whole(const cJSON* o, const char* key, const std::string& source, const std::string& at);
bool boolean(const cJSON* o, const char* key, const std::string& source, const std::string& at);
std::string text(const cJSON* o, const char* key, const std::string& source, const std::string& at);
const cJSON* array(const cJSON* o, const char* key, const std::string& source, const std::string& at);
const cJSON* object(const cJSON* o, const char* key, const std::string& source,
                    const std::string& at);
Eigen::Vector2d vec2(const cJSON* o, const char* key, const std::string& source,
                     const std::string& at);

// The strict-JSON check and cJSON's parse of a top-level object whose "format" is `format`
// and "version" 1. The caller owns the tree (cJSON_Delete).
cJSON* parse_phantom(const std::string& text, const std::string& source, const char* format);
// The text of a phantom file, refusing one above the strict-JSON size limit before reading.
std::string read_phantom_text(const std::string& path);

std::string mm(double v);  // "2.5 mm", for messages

}  // namespace carm::fit::phantom_json
