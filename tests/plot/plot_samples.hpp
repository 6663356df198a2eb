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

// (alpha index, beta index) of the orientations left out of the fit.
bool held_out(int ia, int ib);

// 54 views from Table 1; views (ia + ib) % 13 == 5 have 2 rejected points; log stages
// "m2.stage1" (4 iterations), "m2" (11), "m2.refit1" (3); axis check per view; cv over
// degrees 0..4 x 0..4 with (2, 3) chosen; a 5 x 5 uncertainty grid. kind M2.
FitResult sample_fit();

// sample_fit() as model M1: no cross-validation rows.
FitResult sample_fit_m1();

}  // namespace carm::fit::test
