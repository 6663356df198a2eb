// Hand-built fit results with known numbers for the SVG report tests: the residual grid is
// the paper's Table 1 (model M1, SID 900 mm), two orientations held out.
#pragma once

#include "calib/calibrate.hpp"

#include <string>

namespace carm::fit::test {

extern const double kAlphas[7];
extern const double kBetas[8];
extern const double kTable1Max[7][8];
extern const double kTable1Mean[7][8];
extern const char* const kTable1MaxText[7][8];  // the paper's printed max values

// The number of non-overlapping occurrences of `what` in `s`.
int count(const std::string& s, const std::string& what);

// (alpha index, beta index) of the orientations left out of the fit.
bool held_out(int ia, int ib);

// 54 views from Table 1; views (ia + ib) % 13 == 5 have 2 rejected points; log stages
// "m2.stage1" (4 iterations), "m2" (11), "m2.refit1" (3); axis check per view; cv over
// degrees 0..4 x 0..4 with (2, 3) chosen; a 5 x 5 uncertainty grid. kind M2.
FitResult sample_fit();

// sample_fit() as model M1: no cross-validation rows.
FitResult sample_fit_m1();

// sample_fit() as model Flex: flex_cv rows "m2" (base, 0.50 px), "aspect+skew" (0.49),
// "gravity order 1" (0.12, chosen), "gravity order 2" (0.13); gravity basis order 1 with
// channels rot.x (4 terms), t.y (4 terms) and focal (4 terms, all 0); the parameter table
// has the rot.x and t.y rows (rot.x[1] and t.y[1] held), not the focal ones.
FitResult sample_fit_flex();

// sample_fit() with flex tried and not chosen: the same flex_cv rows with "m2" chosen,
// model kind M2 (no flex terms).
FitResult sample_fit_flex_rejected();

}  // namespace carm::fit::test
