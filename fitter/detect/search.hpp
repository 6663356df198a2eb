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

// One run of the pipeline on `f_dark` (CV_32F, wires dark) starting at wire width
// `w_start` px; `reestimate`: redo once at `reestimate_fraction` of the wires' measured
// diameter when that differs by 1.4x (detect.cpp).
ViewDetection detect_at_width(const cv::Mat& f_dark, const Board& board, const DetectOptions& opt,
                              double w_start, bool reestimate,
                              double reestimate_fraction = kFilterWidthPerDiameter);

// `f`: CV_32F as stored. Tries the polarity opt.wires_dark first (then the other, unless
// opt.polarity_from_image is false), and the given width, or the estimated one(s) then
// 4/3, 2 and 2/3 times the first, and last (first polarity only) the detector's former
// fixed start: 3 px, redone at the full measured diameter (a superset of what it labelled). Returns the first labelled view, or the first attempt's refusal
// with what was tried appended.
ViewDetection detect_scale_free(const cv::Mat& f, const Board& board, const DetectOptions& opt);

}  // namespace carm::fit::detail
