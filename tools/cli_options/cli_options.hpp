// The small option helpers that carm-detect, carm-xray-sim and carm-sim share, so their
// usage errors read alike: "PROGRAM: MESSAGE", the usage text, exit status 2.
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace carm::cli {

// One command line: its name (the message prefix) and the usage text printed after a
// usage error. Both must outlive the Program (string literals in practice).
struct Program {
  const char* name;
  const char* usage;

  // Prints "NAME: MESSAGE\n" and the usage text to stderr, then exits with status 2.
  [[noreturn]] void usage_error(const std::string& message) const {
    // Usage errors come before any output is opened: say so, as every failure does.
    std::fprintf(stderr, "%s: %s\nNothing was written.\n%s", name, message.c_str(), usage);
    std::exit(2);
  }

  // `text` as a finite decimal number; anything else (empty, trailing characters, out of
  // range, inf, nan) is the usage error `OPTION: expected a number, got "TEXT"`.
  double number(const std::string& option, const std::string& text) const {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || errno != 0 || !std::isfinite(v))
      usage_error(option + ": expected a number, got \"" + text + "\"");
    return v;
  }

  // `text` as a whole number in [lo, hi] (a seed, a count): "1.5", "-1" for a seed, or
  // "1e30" are usage errors naming the option, never a silent truncation.
  long long integer(const std::string& option, const std::string& text, long long lo,
                    long long hi) const {
    const double v = number(option, text);
    if (v != std::floor(v) || v < double(lo) || v > double(hi))
      usage_error(option + ": expected a whole number in [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "], got \"" + text + "\"");
    return static_cast<long long>(v);
  }

  // The value after argv[*i] (advancing *i), or the usage error "OPTION needs a value".
  const char* value(int argc, char** argv, int* i) const {
    if (*i + 1 >= argc) usage_error(std::string(argv[*i]) + " needs a value");
    return argv[++*i];
  }
};

}  // namespace carm::cli
