// A number with a fixed count of decimals for messages and notes ("%.*f"): the one
// formatter of the input checks, the read-out checks and the truth matching.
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
