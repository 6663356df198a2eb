#include "util/utf8.hpp"

namespace carm::fit {

std::size_t utf8_sequence_length(std::string_view s) {
  const auto b = [&](std::size_t i) {
    return i < s.size() ? static_cast<unsigned char>(s[i]) : 0u;
  };
  const unsigned c = b(0);
  if (c < 0x80) return s.empty() ? 0 : 1;
  std::size_t n = 0;
  unsigned lo = 0x80, hi = 0xBF;  // the second byte's range (excludes overlongs, surrogates)
  if (c >= 0xC2 && c <= 0xDF)
    n = 2;
  else if (c == 0xE0)
    n = 3, lo = 0xA0;
  else if (c == 0xED)
    n = 3, hi = 0x9F;
  else if (c >= 0xE1 && c <= 0xEF)
    n = 3;
  else if (c == 0xF0)
    n = 4, lo = 0x90;
  else if (c >= 0xF1 && c <= 0xF3)
    n = 4;
  else if (c == 0xF4)
    n = 4, hi = 0x8F;
  bool ok = n > 0 && b(1) >= lo && b(1) <= hi;
  for (std::size_t i = 2; ok && i < n; ++i) ok = b(i) >= 0x80 && b(i) <= 0xBF;
  return ok ? n : 0;
}

bool valid_utf8(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8_sequence_length(s.substr(i));
    if (n == 0) return false;
    i += n;
  }
  return true;
}

}  // namespace carm::fit
