// Section 6 of the fit report SVG: the flex cross-validation (held-out mean per candidate,
// the rigid base and the chosen candidate marked) and the fitted flex terms (each channel's
// function over the calibrated alpha range at three beta values, and the free terms with
// value and sigma). Internal to fit_report_svg; drawn only when the result has flex_cv rows.
#pragma once

#include "calib/calibrate.hpp"
#include "plot/svg_page.hpp"

namespace carm::fit::plot {

void flex_section(Page& pg, const FitResult& fit);

}  // namespace carm::fit::plot
