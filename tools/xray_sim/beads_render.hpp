// X-ray images of a bead phantom (board/beads.hpp: a plate of spheres or a 3-D bead
// phantom) under a known 3x4 projection. Each sample's ray from the source is cut by every
// sphere exactly: chord 2 sqrt(r^2 - d^2), d the ray's distance from the centre (at any
// incidence, so a sphere's perspective shadow is exact). The substrate is a slab
// substrate_thickness_mm thick about Z = substrate_z_mm, crossed over thickness / |cos| of
// the incidence where the ray meets its mid-plane inside the outline; a bead whose centre
// lies inside the slab's outline displaces its material where the chord and the slab overlap.
// Everything after the geometry (supersampling, intensifier, clutter, collimator, blur,
// Poisson noise, bits, invert) is render_xray's (xray_render.hpp).
#pragma once

#include <opencv2/core.hpp>

#include "board/beads.hpp"
#include "model/model.hpp"
#include "xray_sim/xray_sim.hpp"

namespace carm::fit {

// One image (CV_16U, or CV_8U when bits == 8), as render_xray. Every bead must lie in front
// of the source. Throws std::invalid_argument for bad options, a degenerate P or a bead
// behind the source.
cv::Mat render_beads(const BeadPhantom& phantom, const Mat34& P, const XrayOptions& opt);

// The noise-free, unblurred line integral sum(mu * length) along the ray through pixel
// (u, v) (one ray, no supersampling, no intensifier): for tests of the geometry.
double beads_line_integral(const BeadPhantom& phantom, const Mat34& P, double u, double v);

}  // namespace carm::fit
