// A number with a fixed count of decimals for messages and notes ("%.*f"): the one
// formatter of the input checks, the read-out checks, the truth matching, calibrate()'s
// notes and reasons, and the report's summary.
#pragma once

#include <cstdio>
#include <string>

namespace carm::fit {

inline std::string decimals(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

}  // namespace carm::fit
