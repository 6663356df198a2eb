// One wording for an option value outside its range, so every tool refuses alike:
//   "--sid: 100 mm is outside [300, 2000] mm"
// The tools print it as a usage error (exit 2). Ranges of physical inputs come from
// dataset/physical_ranges.hpp.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

namespace carm::fit {

// "" when lo <= value <= hi (NaN is outside); else the message naming `option`.
inline std::string range_error(const std::string& option, double value, double lo, double hi,
                               const std::string& unit = "") {
  if (value >= lo && value <= hi) return "";
  const std::string u = unit.empty() ? "" : " " + unit;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%.6g%s is outside [%.6g, %.6g]%s", value, u.c_str(), lo, hi,
                u.c_str());
  return option + ": " + buf;
}

}  // namespace carm::fit
