// The detection options carm-detect and carm-fit share (docs/usage.md, docs/detection.md):
// one parser, one usage text, and one summary of why the views were refused, so that both
// tools take the same flags and give the same advice.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "detect/detect.hpp"

namespace carm::fit {

// A bad value of a detection option; the message names the option. The tools report it
// as a usage error (exit 2).
struct DetectOptionError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// If args[*i] is a detection option, applies it to `opt` (advancing *i past its value)
// and returns true; false for any other argument (args and *i untouched).
// Throws DetectOptionError for a missing or bad value.
bool parse_detect_option(const std::vector<std::string>& args, std::size_t* i,
                         DetectOptions* opt);

// The usage lines of those options: two spaces, the flag, its description from `column`.
std::string detect_options_usage(int column);

// One line when no view was usable: how many views, the most common refusal (its text up
// to the first detail) with its count, and what to try for it. "" when some view is ok
// or there are none.
std::string refusal_summary(const std::vector<ViewDetection>& detections,
                            const DetectOptions& opt);

}  // namespace carm::fit
