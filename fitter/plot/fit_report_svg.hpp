// The fit report as pictures: one self-contained SVG page that mirrors the paper's Table 1
// (residuals over the orientation grid), Fig. 8 (the LM iterations) and Fig. 9 (the axis
// check), plus the cross-validation curve, the projection uncertainty over (alpha, beta)
// and, for results that tried flex, the flex cross-validation and the fitted flex terms.
// How to read it: docs/report.md.
#pragma once

#include "calib/calibrate.hpp"

#include <string>
#include <vector>

namespace carm::fit {

// Renders `fit` as an SVG 1.1 document (UTF-8, viewBox 0 0 800 H, width 210 mm so that it
// prints at A4 width; no scripts, no external fonts or images).
// `title` is any text (escaped for XML; invalid UTF-8 bytes and control characters are
// replaced by '?'). Sections whose data are empty are replaced by one line saying why.
// Non-finite numbers are drawn as "n/a" and left out of scales.
// Deterministic: the same input gives the same bytes (no time, no locale dependence).
// Pure and thread-safe; never throws except std::bad_alloc.
std::string fit_report_svg(const FitResult& fit, const std::string& title);

namespace plot {

// `text` escaped for XML character data and attribute values (& < > " '), with invalid
// UTF-8 sequences and the control characters XML 1.0 forbids replaced by '?'.
std::string xml_escape(const std::string& text);

// Round tick values (1, 2, 5 x 10^k steps) covering [lo, hi], about `target` of them
// (at least 2 when lo < hi). Ticks lie inside [lo, hi] (within 1e-9 of the step).
std::vector<double> nice_ticks(double lo, double hi, int target);

// A round number >= x (1, 2, 2.5, 5 x 10^k); used for scale maxima. x <= 0 gives 1.
double nice_ceil(double x);

}  // namespace plot
}  // namespace carm::fit
