// check_strict_json: one cursor over the text, a recursive descent bounded by max_depth, and
// a stack of path segments so that every message names the field. Nothing is copied but
// the keys of the open objects (to find a key given twice).
#include "json_strict.hpp"

#include <sys/stat.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <unordered_set>

#include "util/utf8.hpp"

namespace carm::fit {

namespace {

// A path segment: a key of an object, or an index of an array.
struct Segment {
  std::string key;
  std::size_t index = 0;
  bool is_index = false;
};

bool plain_key(const std::string& k) {
  if (k.empty()) return false;
  for (unsigned char c : k)
    if (!(std::isalnum(c) || c == '_' || c == '-')) return false;
  return !std::isdigit(static_cast<unsigned char>(k[0]));
}

class Scanner {
 public:
  Scanner(std::string_view text, const std::string& file, const JsonLimits& limits,
          const JsonKeepKey* keep)
      : s_(text), file_(file), lim_(limits), keep_(keep) {}

  std::vector<JsonSpan> run() {
    if (s_.size() > lim_.max_file_bytes)
      fail_at(0, "file is " + std::to_string(s_.size()) + " bytes, above the limit of " +
                     std::to_string(lim_.max_file_bytes) + " bytes (max_file_bytes)");
    if (s_.size() >= 3 && s_.substr(0, 3) == "\xEF\xBB\xBF")
      fail_at(0, "starts with a UTF-8 byte-order mark; save the file as UTF-8 without BOM");
    skip_ws();
    if (pos_ == s_.size()) fail_at(pos_, "empty file; expected a JSON value");
    value(0);
    skip_ws();
    if (pos_ != s_.size()) {
      path_.clear();
      const char c = s_[pos_];
      fail_at(pos_, c == '{' || c == '['
                        ? std::string("a second JSON value after the first; a file holds one")
                        : "unexpected text after the JSON value; remove it");
    }
    return std::move(spans_);
  }

 private:
  std::string path() const {
    if (path_.empty()) return "top level";
    std::string p;
    for (const Segment& g : path_) {
      if (g.is_index)
        p += "[" + std::to_string(g.index) + "]";
      else if (plain_key(g.key))
        p += (p.empty() ? "" : ".") + g.key;
      else
        p += "[\"" + printable(g.key) + "\"]";
    }
    return p;
  }

  // A key or token as it may appear in a one-line message.
  static std::string printable(std::string_view t, std::size_t max = 40) {
    std::string out;
    for (unsigned char c : t.substr(0, max)) {
      if (c < 0x20 || c == 0x7f) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\x%02x", c);
        out += buf;
      } else {
        out += static_cast<char>(c);
      }
    }
    if (t.size() > max) out += "...";
    return out;
  }

  [[noreturn]] void fail_at(std::size_t at, const std::string& what) const {
    std::size_t line = 1, line_start = 0;
    for (std::size_t i = 0; i < at && i < s_.size(); ++i)
      if (s_[i] == '\n') ++line, line_start = i + 1;
    throw JsonError(file_ + ": line " + std::to_string(line) + ", column " +
                    std::to_string(at - line_start + 1) + ": " + path() + ": " + what);
  }

  bool at_end() const { return pos_ >= s_.size(); }
  char peek() const { return at_end() ? '\0' : s_[pos_]; }

  void skip_ws() {
    while (!at_end() &&
           (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r'))
      ++pos_;
  }

  void expect_more(const char* what) const {
    if (at_end()) fail_at(pos_, std::string("the file ends inside ") + what + "; it is cut short");
  }

  void value(int depth) {
    skip_ws();
    expect_more("a value");
    const char c = s_[pos_];
    if (c == '{') return object(depth + 1);
    if (c == '[') return array(depth + 1);
    if (c == '"') return string(false, nullptr);
    if (c == '-' || (c >= '0' && c <= '9')) return number();
    word();
  }

  void check_depth(int depth) const {
    if (depth > lim_.max_depth)
      fail_at(pos_, "nested deeper than " + std::to_string(lim_.max_depth) +
                        " arrays and objects (max_depth)");
  }

  void object(int depth) {
    check_depth(depth);
    ++pos_;  // '{'
    std::unordered_set<std::string> keys;
    // Keys are offered to keep_ only outside a value already being skipped.
    const bool ask = keep_ && skipping_ == 0;
    const std::string here = ask && !path_.empty() ? path() : std::string();
    skip_ws();
    if (peek() == '}') {
      ++pos_;
      return;
    }
    for (;;) {
      skip_ws();
      expect_more("an object");
      if (peek() != '"')
        fail_at(pos_, peek() == '}' ? "a comma before '}'; remove it"
                                    : "expected a key in double quotes");
      const std::size_t key_at = pos_;
      std::string key;
      string(true, &key);
      path_.push_back({key, 0, false});
      if (!keys.insert(key).second) fail_at(key_at, "key given twice in one object; keep one");
      skip_ws();
      expect_more("an object");
      if (peek() != ':') fail_at(pos_, "expected ':' after the key");
      ++pos_;
      skip_ws();
      const std::size_t begin = pos_;
      const bool drop = ask && !(*keep_)(here, key);
      skipping_ += drop;
      value(depth);
      skipping_ -= drop;
      if (drop) spans_.push_back({begin, pos_});
      path_.pop_back();
      skip_ws();
      expect_more("an object");
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() == '}') {
        ++pos_;
        return;
      }
      fail_at(pos_, "expected ',' or '}' in an object");
    }
  }

  void array(int depth) {
    check_depth(depth);
    ++pos_;  // '['
    skip_ws();
    if (peek() == ']') {
      ++pos_;
      return;
    }
    path_.push_back({std::string(), 0, true});
    for (;;) {
      value(depth);
      skip_ws();
      expect_more("an array");
      if (peek() == ',') {
        ++pos_;
        skip_ws();
        if (peek() == ']') fail_at(pos_, "a comma before ']'; remove it");
        ++path_.back().index;
        continue;
      }
      if (peek() == ']') {
        ++pos_;
        path_.pop_back();
        return;
      }
      fail_at(pos_, "expected ',' or ']' in an array");
    }
  }

  // true, null, false; anything else that starts a value is named.
  void word() {
    const std::size_t start = pos_;
    std::size_t end = pos_;
    while (end < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[end])) || s_[end] == '_'))
      ++end;
    const std::string_view w = s_.substr(start, end - start);
    if (w == "true" || w == "false" || w == "null") {
      pos_ = end;
      return;
    }
    std::string lower;
    for (char ch : w) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (lower == "nan" || lower == "inf" || lower == "infinity")
      fail_at(start, std::string(w) +
                         " is not a JSON number (JSON has no NaN or infinity); give a finite "
                         "number");
    if (w.empty())
      fail_at(start, peek() == '+'   ? "a number may not start with '+'; remove it"
                     : peek() == '.' ? "a number needs a digit before '.'"
                                     : "unexpected character '" + printable(s_.substr(start, 1)) +
                                           "'; expected a JSON value");
    fail_at(start, "unexpected word '" + printable(w) +
                       "'; expected a JSON value (strings need "
                       "double quotes)");
  }

  void number() {
    const std::size_t start = pos_;
    auto digits = [&] {
      const std::size_t from = pos_;
      while (!at_end() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
      return pos_ - from;
    };
    if (peek() == '-') ++pos_;
    if (peek() == 'I' || peek() == 'i' || peek() == 'N' || peek() == 'n') {
      pos_ = start + 1;
      const std::size_t w = pos_;
      while (!at_end() && std::isalpha(static_cast<unsigned char>(s_[pos_]))) ++pos_;
      fail_at(start, "-" + printable(s_.substr(w, pos_ - w)) +
                         " is not a JSON number (JSON has no NaN or infinity); give a finite "
                         "number");
    }
    const std::size_t int_at = pos_;
    const std::size_t n_int = digits();
    if (n_int == 0) fail_at(start, "'-' must be followed by a digit");
    if (n_int > 1 && s_[int_at] == '0')
      fail_at(start, "number " + printable(token_from(start)) +
                         " has a leading zero (JSON forbids them); write it without");
    if (peek() == '.') {
      ++pos_;
      if (digits() == 0) fail_at(start, "a number needs a digit after '.'");
    }
    if (peek() == 'e' || peek() == 'E') {
      ++pos_;
      if (peek() == '+' || peek() == '-') ++pos_;
      if (digits() == 0) fail_at(start, "a number needs a digit in its exponent");
    }
    if (!at_end() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '.'))
      fail_at(start, "not a number: " + printable(token_from(start)));
    const std::string t(s_.substr(start, pos_ - start));
    const double v = std::strtod(t.c_str(), nullptr);
    if (!std::isfinite(v))
      fail_at(start,
              "number " + printable(t) + " overflows a double to infinity; give a finite number");
  }

  std::string_view token_from(std::size_t start) const {
    std::size_t end = start;
    while (end < s_.size() && !std::strchr(" \t\r\n,]}", s_[end])) ++end;
    return s_.substr(start, end - start);
  }

  static int hex(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  }

  unsigned hex4(std::size_t at) const {
    if (at + 4 > s_.size()) fail_at(at, "\\u needs four hex digits");
    unsigned v = 0;
    for (std::size_t i = 0; i < 4; ++i) {
      const int h = hex(s_[at + i]);
      if (h < 0) fail_at(at, "\\u needs four hex digits");
      v = v * 16 + static_cast<unsigned>(h);
    }
    return v;
  }

  // One UTF-8 sequence at `at` (first byte >= 0x80): its length, or fail naming the byte.
  std::size_t utf8(std::size_t at) const {
    const std::size_t n = utf8_sequence_length(s_.substr(at));
    if (n == 0) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "0x%02X", static_cast<unsigned char>(s_[at]));
      fail_at(at, std::string("invalid UTF-8 (byte ") + buf + "); save the file as UTF-8");
    }
    return n;
  }

  // A string at pos_ ('"'). `is_key`: the text goes to *out (keys only, bounded by the
  // string limit). Values are scanned, never copied.
  void string(bool is_key, std::string* out) {
    const std::size_t start = pos_++;
    std::size_t bytes = 0;
    const auto grow = [&](std::size_t n) {
      bytes += n;
      if (bytes > lim_.max_string_bytes)
        fail_at(start, std::string(is_key ? "key" : "string") + " longer than " +
                           std::to_string(lim_.max_string_bytes) +
                           " bytes (max_string_bytes); shorten it");
    };
    for (;;) {
      if (at_end()) fail_at(start, "the file ends inside a string; a closing '\"' is missing");
      const unsigned char c = static_cast<unsigned char>(s_[pos_]);
      if (c == '"') {
        ++pos_;
        return;
      }
      if (c < 0x20)
        fail_at(pos_, "control character " + printable(s_.substr(pos_, 1)) +
                          " inside a string; write it as an escape (\\n, \\t, \\u00XX)");
      if (c == '\\') {
        const std::size_t esc = pos_;
        if (pos_ + 1 >= s_.size()) fail_at(esc, "the file ends inside an escape");
        const char e = s_[pos_ + 1];
        pos_ += 2;
        if (std::strchr("\"\\/bfnrt", e) && e != '\0') {
          grow(1);
          if (out)
            out->push_back(e == 'n'   ? '\n'
                           : e == 't' ? '\t'
                           : e == 'r' ? '\r'
                           : e == 'b' ? '\b'
                           : e == 'f' ? '\f'
                                      : e);
          continue;
        }
        if (e != 'u')
          fail_at(esc, "invalid escape \\" + printable(std::string(1, e)) + " in a string");
        unsigned cp = hex4(pos_);
        pos_ += 4;
        if (cp == 0) fail_at(esc, "\\u0000 in a string (carm's JSON reader would cut it there)");
        if (cp >= 0xDC00 && cp <= 0xDFFF) fail_at(esc, "unpaired low surrogate \\u in a string");
        if (cp >= 0xD800 && cp <= 0xDBFF) {
          if (s_.substr(pos_, 2) != "\\u") fail_at(esc, "unpaired high surrogate \\u in a string");
          const unsigned lo = hex4(pos_ + 2);
          if (lo < 0xDC00 || lo > 0xDFFF) fail_at(esc, "unpaired high surrogate \\u in a string");
          pos_ += 6;
          cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
        }
        const std::size_t n = cp < 0x80 ? 1 : cp < 0x800 ? 2 : cp < 0x10000 ? 3 : 4;
        grow(n);
        if (out) append_utf8(out, cp);
        continue;
      }
      const std::size_t n = c < 0x80 ? 1 : utf8(pos_);
      grow(n);
      if (out) out->append(s_.data() + pos_, n);
      pos_ += n;
    }
  }

  static void append_utf8(std::string* out, unsigned cp) {
    if (cp < 0x80) {
      out->push_back(static_cast<char>(cp));
    } else if (cp < 0x800) {
      out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else if (cp < 0x10000) {
      out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else {
      out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    }
  }

  std::string_view s_;
  const std::string& file_;
  const JsonLimits& lim_;
  const JsonKeepKey* keep_;
  std::size_t pos_ = 0;
  std::vector<Segment> path_;
  std::vector<JsonSpan> spans_;
  int skipping_ = 0;  // > 0 inside a value whose key keep_ refused
};

}  // namespace

void check_strict_json(std::string_view text, const std::string& file, const JsonLimits& limits) {
  Scanner(text, file, limits, nullptr).run();
}

std::vector<JsonSpan> check_strict_json(std::string_view text, const std::string& file,
                                        const JsonLimits& limits, const JsonKeepKey& keep) {
  return Scanner(text, file, limits, &keep).run();
}

void blank_json_spans(std::string& text, const std::vector<JsonSpan>& spans) {
  for (const JsonSpan& sp : spans) {
    if (sp.end > text.size() || sp.end < sp.begin + 4) continue;  // "null" itself or shorter
    text.replace(sp.begin, 4, "null");
    // Keep newlines so that line numbers of the rest stay right.
    for (std::size_t i = sp.begin + 4; i < sp.end; ++i)
      if (text[i] != '\n') text[i] = ' ';
  }
}

json::Tree parse_strict_json(std::string_view text, const std::string& file,
                             const JsonLimits& limits) {
  check_strict_json(text, file, limits);
  json::Tree root(cJSON_ParseWithLength(text.data(), text.size()));
  // Strict text cJSON still refuses: only an allocation failure.
  if (!root) throw JsonError(file + ": out of memory while parsing the JSON");
  return root;
}

std::string read_json_text(const std::string& path, const JsonLimits& limits) {
  const auto too_big = [&](const std::string& size) {
    return JsonError(path + ": file is " + size + " bytes, above the limit of " +
                     std::to_string(limits.max_file_bytes) + " bytes (max_file_bytes); " +
                     "is this the right file?");
  };
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw JsonError(path + ": cannot open: " + std::strerror(errno));
  struct stat st{};
  const bool have_stat = ::fstat(::fileno(f), &st) == 0;
  if (have_stat && S_ISDIR(st.st_mode)) {
    std::fclose(f);
    throw JsonError(path + ": is a folder, not a file");
  }
  if (have_stat && S_ISREG(st.st_mode) &&
      static_cast<unsigned long long>(st.st_size) > limits.max_file_bytes) {
    std::fclose(f);
    throw too_big(std::to_string(static_cast<long long>(st.st_size)));
  }
  std::string s;
  if (S_ISREG(st.st_mode)) s.reserve(static_cast<std::size_t>(st.st_size));
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
    if (s.size() + n > limits.max_file_bytes) {
      std::fclose(f);
      throw too_big("more than " + std::to_string(limits.max_file_bytes));
    }
    s.append(buf, n);
  }
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) throw JsonError(path + ": read error");
  return s;
}

}  // namespace carm::fit
