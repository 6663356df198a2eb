// Numbers as text, the one formatter of the fitter and its tools: a fixed count of decimals
// ("%.*f": the input checks, the read-out checks, the truth matching, calibrate()'s notes and
// reasons, the report's summary, initialize()'s and the dewarp's refusals), of significant
// digits ("%.*g": values of any magnitude, such as a focal length that came out negative or a
// distortion coefficient), or every digit ("%.17g": the text that reads back to the same
// double, for the JSON files, the exports and messages that quote a value as written).
#pragma once

#include <cstdio>
#include <string>

namespace carm::fit {

inline std::string decimals(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

// printf's "%g" is significant(v, 6).
inline std::string significant(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

inline std::string exact_text(double v) {
  return significant(v, 17);
}

}  // namespace carm::fit
