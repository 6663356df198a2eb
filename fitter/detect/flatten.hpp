// The background under the wires. What clutter (anatomy, the table, catheters wider than
// a wire), the heel effect and collimator shutters add to an X-ray image is taken out
// before crossings are looked for, and the shuttered or dark parts of the image are
// marked so that no wire profile reads them. Internal to carm_detect (docs/detection.md
// step 2).
#pragma once

#include <opencv2/core.hpp>

namespace carm::fit::detail {

struct Flattened {
  cv::Mat flat;          // CV_32F: smoothed - background, wires < 0, 0 where not exposed
  cv::Mat exposed;       // CV_8U: 255 where the beam is open (shutters, dark surround: 0)
  double sigma = 1;      // noise sigma of the smoothed image in the exposed field
  double blur_gain = 1;  // sigma / the raw image's noise sigma
  double exposed_fraction = 1;
  bool quanta = false;  // every background value > 0: transmitted quanta, contrast is relative
};

// `raw` and `smoothed` (Gaussian, `blur_sigma` px) hold the same image with the wires dark;
// `w` is the projected wire width, px. The background is a grey-scale closing, which fills
// anything as narrow as a wire crossing or a dot but keeps wider structure and edges. In
// an image of positive values (transmitted quanta), pixels whose background is below a
// sixth of the bright field, and a margin around them for the penumbra, are not exposed.
Flattened flatten_background(const cv::Mat& raw, const cv::Mat& smoothed, double w,
                             double blur_sigma);

}  // namespace carm::fit::detail
