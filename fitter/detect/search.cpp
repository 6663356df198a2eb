#include "detect/search.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "detect/scale.hpp"

namespace carm::fit::detail {

ViewDetection detect_scale_free(const cv::Mat& f, const Board& board, const DetectOptions& opt) {
  const bool width_given = opt.wire_width_px > 0;
  std::vector<bool> polarities{opt.wires_dark};
  if (opt.polarity_from_image) polarities.push_back(!opt.wires_dark);
  WireScale est;
  if (!width_given || polarities.size() > 1) est = estimate_wire_scale(f);
  // The polarity with clearly the stronger ridges first: only the order (the time) follows
  // from it, both are tried.
  if (polarities.size() > 1) {
    const double first = opt.wires_dark ? est.strength_dark : est.strength_bright;
    const double other = opt.wires_dark ? est.strength_bright : est.strength_dark;
    if (other > 1.5 * first) polarities = {!opt.wires_dark, opt.wires_dark};
  }
  // A label found at a width its own wires do not confirm (their measured diameter off the
  // filters' by more than 1.45x, or too few measured: a clutter peak taken for the wires)
  // is kept only if no confirmed one follows: under smooth clutter such a view had 8 points
  // more than 1 px off (bench/detect/conditions.py, clutter 0.5).
  auto confirmed = [&](const ViewDetection& d, double found_at) {
    if (width_given) return true;
    if (!(d.wire_diameter_px > 0)) return false;
    const double r = found_at / (kFilterWidthPerDiameter * d.wire_diameter_px);
    return r > 1 / 1.45 && r < 1.45;
  };
  // A polarity without ridges above the noise has no wires to find: not searched (an
  // image without a board, or an empty field, is refused at once).
  if (!width_given || polarities.size() > 1) {
    std::vector<bool> kept;
    for (bool dark : polarities)
      if ((dark ? est.over_noise_dark : est.over_noise_bright) >= kMinRidgeOverNoise)
        kept.push_back(dark);
    if (kept.empty()) {
      ViewDetection none;
      none.reason = "no wire-like ridges above the noise in the image (no board in view?)";
      return none;
    }
    polarities = kept;
  }
  ViewDetection unconfirmed;
  ViewDetection first_refusal;
  std::string tried;
  for (size_t pi = 0; pi < polarities.size(); ++pi) {
    const bool dark = polarities[pi];
    cv::Mat f_dark = dark ? f : cv::Mat(-f);
    std::vector<double> widths;
    if (width_given) {
      widths = {opt.wire_width_px};
    } else {
      // Each peak of the ridge response (thinnest first), then the first at the full
      // diameter (thin wires in noise), 2x and 2/3: the estimate is good to about 30 %
      // (flat wires, blur, a pyramid step).
      for (double e : dark ? est.widths_dark : est.widths_bright)
        if (widths.size() < 2) widths.push_back(std::clamp(kFilterWidthPerDiameter * e, 1.5, 40.0));
      if (widths.empty()) widths.push_back(3.0);
      const double w0 = widths[0];
      for (double f : {1.0 / kFilterWidthPerDiameter, 2.0, 1.0 / 1.5})
        widths.push_back(std::clamp(f * w0, 1.5, 40.0));
    }
    // The former default as the last try: 3 px, redone at the full measured diameter.
    const size_t legacy = !width_given && pi == 0 ? widths.size() : size_t(-1);
    if (legacy != size_t(-1)) widths.push_back(3.0);
    std::string ws;
    for (size_t k = 0; k < widths.size(); ++k) {
      const double w = widths[k];
      // A width within 10 % of one tried already finds the same crossings (the legacy
      // pass's refit differs, it runs anyway).
      bool seen = false;
      for (size_t j = 0; j < k && k != legacy; ++j) seen |= std::abs(widths[j] / w - 1) < 0.1;
      if (seen) continue;
      double found_at = w;
      ViewDetection det = detect_at_width(f_dark, board, opt, w, !width_given,
                                          k == legacy ? 1.0 : kFilterWidthPerDiameter, &found_at);
      det.wires_dark = dark;
      if (det.ok && confirmed(det, found_at)) return det;
      if (det.ok) {
        if (!unconfirmed.ok || det.points.size() > unconfirmed.points.size()) unconfirmed = det;
        continue;
      }
      if (first_refusal.reason.empty()) first_refusal = det;
      char buf[32];
      std::snprintf(buf, sizeof buf, "%s%.1f", ws.empty() ? "" : ", ", w);
      ws += buf;
    }
    tried += (tried.empty() ? "" : "; ") + std::string(dark ? "wires dark" : "wires bright") +
             " at " + ws + " px";
  }
  if (unconfirmed.ok) return unconfirmed;
  first_refusal.reason += " [tried " + tried + "]";
  return first_refusal;
}

}  // namespace carm::fit::detail
