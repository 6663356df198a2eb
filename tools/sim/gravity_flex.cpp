#include "sim/gravity_flex.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace carm::fit {

void GravityFlex::validate() const {
  auto bad = [](const std::string& what) { throw std::invalid_argument("gravity flex: " + what); };
  if (!(scale >= 0.0) || !std::isfinite(scale)) bad("scale must be finite and >= 0");
  if (!(std::fabs(gravity_tilt_deg) <= 10.0)) bad("gravity_tilt_deg must be within +-10 deg");
  if (!std::isfinite(gravity_tilt_dir_deg)) bad("gravity_tilt_dir_deg must be finite");
  if (!(arc_radius_mm >= 100.0 && arc_radius_mm <= 2000.0))
    bad("arc_radius_mm must be in [100, 2000] mm");
  for (double k : {source_in_plane_mm, source_out_of_plane_mm, detector_in_plane_mm,
                   detector_out_of_plane_mm, slide_mm, slide_play_mm})
    if (!(k >= 0.0 && k <= 200.0)) bad("compliances and play must be in [0, 200] mm");
  if (!(torsion_ratio >= 0.0 && torsion_ratio <= 10.0)) bad("torsion_ratio must be in [0, 10]");
  if (!(slide_play_width_g > 0.0 && slide_play_width_g <= 10.0))
    bad("slide_play_width_g must be in (0, 10]");
}

GravityFlex default_gravity_flex(double scale) {
  GravityFlex f;
  f.enabled = true;
  f.scale = scale;
  return f;
}

Vec3 gravity_ref(const GravityFlex& flex) {
  const double t = flex.gravity_tilt_deg * kDegToRad, d = flex.gravity_tilt_dir_deg * kDegToRad;
  // -z leaning by t towards the horizontal direction (cos d, sin d, 0).
  return Vec3(std::sin(t) * std::cos(d), std::sin(t) * std::sin(d), -std::cos(t));
}

Eigen::Matrix<double, 6, 3> quarter_arc_compliance(double radius_mm, double k_in_mm,
                                                   double k_out_mm, double torsion_ratio) {
  // Integrals over theta in [0, pi/2] of the arc q = (y, z) = (-R cos, R sin):
  const double i_cc = kPi / 4;           // cos^2
  const double i_1s2 = 3 * kPi / 4 - 2;  // (1 - sin)^2
  const double i_c1s = 0.5;              // cos (1 - sin)
  const double i_1s = kPi / 2 - 1;       // 1 - sin
  const double i_s1s = 1 - kPi / 4;      // sin (1 - sin)
  const double R = radius_mm, tau = torsion_ratio;
  Eigen::Matrix<double, 6, 3> C = Eigen::Matrix<double, 6, 3>::Zero();
  // In plane: bending moment about x, M = R (cos Fz - (1 - sin) Fy).
  C(1, 1) = k_in_mm * i_1s2;
  C(1, 2) = C(2, 1) = -k_in_mm * i_c1s;
  C(2, 2) = k_in_mm * i_cc;
  C(3, 1) = -k_in_mm / R * i_1s;
  C(3, 2) = k_in_mm / R;  // the integral of cos is 1
  // Out of plane: bending R cos Fx about the in-plane normal, torsion R (sin - 1) Fx.
  C(0, 0) = k_out_mm * (i_cc + tau * i_1s2);
  C(4, 0) = k_out_mm / R * (i_cc - tau * i_s1s);
  C(5, 0) = -k_out_mm / R * (i_c1s + tau * i_c1s);
  return C;
}

namespace {

EndDeflection from_column(const Eigen::Matrix<double, 6, 1>& x) {
  EndDeflection e;
  e.shift_mm = x.head<3>();
  e.tilt_rad = x.tail<3>();
  return e;
}

}  // namespace

Deflection deflect(const GravityFlex& flex, const Vec3& g_mot) {
  Deflection d;
  d.gravity_mot = g_mot;
  const double s = flex.scale, R = flex.arc_radius_mm;
  const auto Cd = quarter_arc_compliance(R, flex.detector_in_plane_mm,
                                         flex.detector_out_of_plane_mm, flex.torsion_ratio);
  const auto Cs = quarter_arc_compliance(R, flex.source_in_plane_mm, flex.source_out_of_plane_mm,
                                         flex.torsion_ratio);
  d.detector = from_column(s * (Cd * g_mot));
  // The source's arc is the mirror image in z: load, shift and (a pseudovector) tilt mirrored.
  const Vec3 g_mirror(g_mot.x(), g_mot.y(), -g_mot.z());
  const EndDeflection m = from_column(s * (Cs * g_mirror));
  d.source.shift_mm = Vec3(m.shift_mm.x(), m.shift_mm.y(), -m.shift_mm.z());
  d.source.tilt_rad = Vec3(-m.tilt_rad.x(), -m.tilt_rad.y(), m.tilt_rad.z());
  // The SID slide gives along the beam: linearly, plus its play taken up smoothly.
  d.detector.shift_mm.z() +=
      s * (flex.slide_mm * g_mot.z() +
           flex.slide_play_mm * std::tanh(g_mot.z() / flex.slide_play_width_g));
  return d;
}

}  // namespace carm::fit
