// The gantry of a simulated C-arm bending under its own weight (carm-sim --flex): physics
// written independently of the fitter's flex bases (fitter/model), so that a fitter is
// judged on a C-arm it was not written to mimic.
//
// The picture (docs/simulator.md, "Gravity flex", has the derivation and the magnitudes):
// the C lies in the y-z plane of the source-motion frame `mot` (x = the beta axis, z = the
// beam). Its back is clamped to the holder; each end (source at z < 0 of the arc's centre,
// detector at z > 0) is a quarter-circle cantilever arc of radius R loaded at its tip by the
// weight of what it carries. Linear elasticity (Castigliano, bending in plane; bending and
// torsion out of plane) gives the tip's displacement and tilt linear in gravity's direction
// in `mot`. The detector also rides the SID drive, a slide along the beam with a lumped
// compliance and a play taken up smoothly (tanh), the one non-linear part: neither a
// polynomial nor a finite trigonometric basis in (alpha, beta) is exact.
//
// Frames and signs: `g` is the unit direction of gravity; a "compliance" below is the tip
// displacement (mm) a load of the end's whole weight along one direction would cause,
// W R^3 / EI, so it is in mm per unit g. Deflections depend on the orientation only, not on
// the SID.
#pragma once

#include "model/model.hpp"

namespace carm::fit {

struct GravityFlex {
  bool enabled = false;  // off: the rigid chain, byte for byte
  double scale = 1.0;    // multiplies every compliance and the play (0 = rigid)
  // Gravity in the reference frame: -z (the beam vertical, source below, at alpha = beta
  // = 0), tilted by gravity_tilt_deg towards the ref azimuth gravity_tilt_dir_deg.
  double gravity_tilt_deg = 0.4, gravity_tilt_dir_deg = 30.0;
  double arc_radius_mm = 600.0;  // R: tilt = (displacement / R) x a factor of order 1
  // W R^3 / EI of each end's arc, in plane (y-z) and out of plane (x), mm per g.
  double source_in_plane_mm = 2.5, source_out_of_plane_mm = 2.0;
  double detector_in_plane_mm = 6.0, detector_out_of_plane_mm = 5.0;
  double torsion_ratio = 1.3;  // EI_out / GJ of the arc's section (a closed box: ~1.3)
  // The detector's SID slide: compliance along the beam and its play, taken up over a
  // gravity component of about play_width_g: z += slide g_z + play tanh(g_z / play_width).
  double slide_mm = 22.0;
  double slide_play_mm = 2.5, slide_play_width_g = 0.3;

  // Throws std::invalid_argument naming the bad field.
  void validate() const;
};

// The flex of the default flex C-arm (the values above, enabled).
GravityFlex default_gravity_flex(double scale = 1.0);

// A rigid motion of one end of the C, in `mot`: tip displacement (mm) and small rotation
// vector (rad) about the tip.
struct EndDeflection {
  Vec3 shift_mm = Vec3::Zero();
  Vec3 tilt_rad = Vec3::Zero();
};

struct Deflection {
  Vec3 gravity_mot = Vec3::Zero();  // unit direction of gravity in `mot`
  EndDeflection source, detector;   // the source's tilt does not move a point focal spot
};

// Unit direction of gravity in the reference frame.
Vec3 gravity_ref(const GravityFlex& flex);

// Tip displacement and tilt per unit load, 6 x 3 (rows: shift x y z mm, tilt x y z rad;
// columns: load along x y z of `mot`) of the detector's arc (its tip towards +z), from
// the closed-form Castigliano integrals over a quarter circle of radius R clamped at
// (y, z) = (-R, 0): in-plane compliance k_in = W R^3 / EI_in, out of plane k_out and
// torsion ratio tau = EI_out / GJ. The source's arc is its mirror image in z.
Eigen::Matrix<double, 6, 3> quarter_arc_compliance(double radius_mm, double k_in_mm,
                                                   double k_out_mm, double torsion_ratio);

// Both ends' deflection for gravity `g_mot` (unit, in `mot`), scaled by flex.scale.
Deflection deflect(const GravityFlex& flex, const Vec3& g_mot);

}  // namespace carm::fit
