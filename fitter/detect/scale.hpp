// The wire width and the wires' polarity from the image itself, before any crossing is
// looked for: a multi-scale ridge response with scale-normalised second derivatives
// (Lindeberg's ridge measure, gamma = 3/4 in t = sigma^2). Internal to carm_detect
// (docs/detection.md, step 1).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace carm::fit::detail {

struct WireScale {
  // Projected wire widths (px) at which dark and bright ridges respond most: every local
  // maximum over scale within half of the strongest, thinnest first (wide bars and
  // catheters respond at a larger scale, sometimes more strongly than the wires). Empty
  // = no ridge response above the noise in that polarity.
  std::vector<double> widths_dark, widths_bright;
  // Ridge strength above the noise (the response's 99th percentile minus that of white
  // noise of the image's level) at its strongest scale, per polarity: the wires' polarity
  // has the larger one (a dark line's flanks give a bright response of about half its own).
  double strength_dark = 0, strength_bright = 0;
  // The strongest excess over the noise's own 99th percentile at that scale, as a fraction
  // of it (HUGE_VAL in a noise-free image). Pure noise gives <= 0.03 (1024 x 1024); the
  // board's wires at 300 quanta and 2 px, >= 5 (bench/detect/conditions.py).
  double over_noise_dark = 0, over_noise_bright = 0;
};

// `f`: CV_32F, one channel, as stored (no polarity flip). Scales from 0.6 to 7 px of
// profile sigma (wire widths of about 2 to 25 px); images up to 8192 px a side, larger
// ones are read on a pyramid level.
WireScale estimate_wire_scale(const cv::Mat& f);

}  // namespace carm::fit::detail
