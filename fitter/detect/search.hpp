// The search over wire width and polarity that makes detection work on images of any
// scale: the width estimated from the image (scale.hpp) and its neighbours, and the other
// polarity when the first finds no board. Internal to carm_detect (docs/detection.md,
// step 1). A label still needs the dot code's margin (code.hpp), so trying more than one
// hypothesis cannot make a wrong label likely: a wrong width or polarity finds no grid.
#pragma once

#include <opencv2/core.hpp>

#include "board/board.hpp"
#include "detect/detect.hpp"

namespace carm::fit::detail {

// The filters (smoothing, ring, profiles) are sized at 3/4 of the wire's measured diameter:
// on rendered round wires of 3.5 and 5 px that gave an rms of 0.017 px against 0.022 -
// 0.025 px at the full diameter, with as many points labelled (at 20000 quanta; at 3000,
// 4 px flat wires: 0.051 against 0.067 px). Thin wires in noise (2 px, 3000 quanta) are
// found only at the full diameter (14 of 14 views against 1): the search tries it second.
constexpr double kFilterWidthPerDiameter = 0.75;

// The sub-pixel fits, though, run at a width set by the wires' measured diameter D (the
// profile's FWHM, below a round wire's diameter) and their contrast-to-noise per pixel
// (the arms' darkness over the raw image's noise sigma), whatever width found the grid:
// 0.75 D at a CNR of 6 or more, 0.85 D at 3.5 or less, linear between. Measured over 14
// views (bench/detect/conditions.py; carm_bench_detect's images): at CNR 6 - 7.7 (20000
// quanta, 3.3 px round wires) rms 0.018 px at 0.75 D, 0.022 px and a mean per-view bias
// 0.010 px at 0.85 D; at CNR 2.3 - 3.7 (3000 quanta: 4 px round, 4.6 px flat, smooth
// clutter, dose 1500) fits at the search's width (0.68 - 1.0 D) left 1 - 2 points 1 px off
// per row and a worst per-view bias of 0.030 px under clutter; at 0.75 D 3 off on 4 px
// round; at 0.85 D none, bias <= 0.009 px (0.9 and 1.0 D: rms and bias grow again).
inline double fit_width_per_diameter(double cnr) {
  const double t = (cnr - 3.5) / (6.0 - 3.5);
  return 0.85 - 0.10 * (t < 0 ? 0.0 : t > 1 ? 1.0 : t);
}

// A polarity whose ridges stand less than this far above the noise's own response
// (WireScale::over_noise_*) is not searched: pure noise gives 0.03, the board's wires at
// the sweep's lowest dose 5 (scale.hpp).
constexpr double kMinRidgeOverNoise = 0.5;

// One run of the pipeline on `f_dark` (CV_32F, wires dark) starting at wire width
// `w_start` px; `reestimate`: redo once at `reestimate_fraction` of the wires' measured
// diameter when that differs by 1.4x, and fit the crossings at that width when it differs
// by more than 10 % (detect.cpp). `found_at_width` (may be null): the width at which the
// crossings were found (ViewDetection::wire_width_px is the one they were fitted at).
ViewDetection detect_at_width(const cv::Mat& f_dark, const Board& board, const DetectOptions& opt,
                              double w_start, bool reestimate,
                              double reestimate_fraction = kFilterWidthPerDiameter,
                              double* found_at_width = nullptr);

// `f`: CV_32F as stored. Tries the polarity opt.wires_dark first (then the other, unless
// opt.polarity_from_image is false), and the given width, or the estimated one(s) then
// 4/3, 2 and 2/3 times the first, and last (first polarity only) the detector's former
// fixed start: 3 px, redone at the full measured diameter (a superset of what it labelled). Returns the first labelled view, or the first attempt's refusal
// with what was tried appended.
ViewDetection detect_scale_free(const cv::Mat& f, const Board& board, const DetectOptions& opt);

}  // namespace carm::fit::detail
