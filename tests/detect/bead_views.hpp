// Synthetic blob lists of a 3-D bead phantom with their truth, from tools/sim's true camera
// (not from the matcher's): for the labeller's tests and bench/detect/bench_beads3d.cpp.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "board/beads.hpp"
#include "detect/bead_match3d.hpp"
#include "detect/blob.hpp"
#include "sim/sim.hpp"

namespace carm::fit::testing {

// What is done to a view's blobs.
struct BeadPerturb {
  double noise_px = 0.1;       // Gaussian sigma on each centre
  double drop = 0.0;           // probability a bead is not detected
  int spurious = 0;            // random blobs added anywhere in the image
  int merged = 0;              // beads whose blob is merged with a neighbour 3-6 px away
  double crop = 1.0;           // the blobs kept lie in a random window of crop x the image
  bool mirror = false;         // the read-out mirrored in u
  double blur_fwhm_px = 2.0;   // added in quadrature to the projected diameter
};

// The hint a view of `carm` at `sid` gives the labeller: the acquisition's SID, the
// detector's pitch and size.
inline BeadViewHint hint_of(const SimCarm& c, double sid) {
  BeadViewHint h;
  h.sid_mm = sid, h.pixel_pitch_mm = c.pixel_pitch_mm, h.width = c.width, h.height = c.height;
  return h;
}

// Truth per blob: the bead id, kSpurious or kMerged.
constexpr int kSpurious = -1, kMerged = -2;

struct BeadView {
  std::vector<Blob> blobs;
  std::vector<int> truth;  // parallel to blobs
  Mat34 P;                 // the true camera (before any mirroring)
  int visible_beads = 0;   // beads whose blob is in the list, unmerged
  bool anchors_in = true;  // every anchor's blob is in the list
};

inline BeadView synth_bead_view(const SimCarm& carm, double alpha, double beta, double sid,
                                const BeadPhantom& ph, const BeadPerturb& pp, SimRng& rng) {
  BeadView out;
  out.P = carm.P(alpha, beta, sid);
  const double f = carm.f(sid);
  const double W = carm.width, H = carm.height;
  const double cw = pp.crop * W, ch = pp.crop * H;
  const double x0 = rng.uniform(0, W - cw), y0 = rng.uniform(0, H - ch);
  auto inside = [&](double u, double v) {
    return u >= x0 && u <= x0 + cw - 1 && v >= y0 && v <= y0 + ch - 1 && u >= 0 && v >= 0 &&
           u <= W - 1 && v <= H - 1;
  };
  // Which beads merge: small ones, chosen at random.
  std::vector<bool> merge(ph.beads.size(), false);
  for (int m = 0; m < pp.merged; ++m) {
    const int k = int(rng.uniform(0, double(ph.beads.size())));
    if (!ph.beads[k].anchor) merge[k] = true;
  }
  for (std::size_t k = 0; k < ph.beads.size(); ++k) {
    const Bead& b = ph.beads[k];
    const Eigen::Vector3d x = out.P * b.position_mm.homogeneous();
    double u = x.x() / x.z(), v = x.y() / x.z();
    const double depth = x.z() / out.P.block<1, 3>(2, 0).norm();
    const double d = std::hypot(b.diameter_mm * f / depth, pp.blur_fwhm_px);
    double z0, z1;
    rng.normal_pair(&z0, &z1);
    u += pp.noise_px * z0, v += pp.noise_px * z1;
    const bool dropped = !b.anchor && rng.uniform() < pp.drop;
    if (!inside(u, v)) {
      if (b.anchor) out.anchors_in = false;
      continue;
    }
    if (dropped) continue;
    Blob bl;
    bl.u = u, bl.v = v, bl.diameter_px = d, bl.contrast = 0.3, bl.quality = pp.noise_px;
    int truth = b.id;
    if (merge[k] && !b.anchor) {
      const double off = rng.uniform(3, 6), ang = rng.uniform(0, 2 * kPi);
      bl.u += 0.5 * off * std::cos(ang), bl.v += 0.5 * off * std::sin(ang);
      bl.diameter_px += off;
      truth = kMerged;
    } else {
      ++out.visible_beads;
    }
    out.blobs.push_back(bl);
    out.truth.push_back(truth);
  }
  for (int s = 0; s < pp.spurious; ++s) {
    Blob bl;
    bl.u = rng.uniform(x0, x0 + cw - 1), bl.v = rng.uniform(y0, y0 + ch - 1);
    bl.diameter_px = rng.uniform(4, 24), bl.contrast = 0.2, bl.quality = 0.3;
    out.blobs.push_back(bl);
    out.truth.push_back(kSpurious);
  }
  if (pp.mirror)
    for (Blob& bl : out.blobs) bl.u = W - 1 - bl.u;
  // The detector's order says nothing: shuffle.
  for (std::size_t i = out.blobs.size(); i > 1; --i) {
    const std::size_t j = std::size_t(rng.uniform(0, double(i)));
    std::swap(out.blobs[i - 1], out.blobs[j]);
    std::swap(out.truth[i - 1], out.truth[j]);
  }
  return out;
}

}  // namespace carm::fit::testing
