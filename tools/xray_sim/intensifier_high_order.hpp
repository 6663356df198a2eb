// The high-order part of an image intensifier's distortion, for the renderer: a smooth
// displacement field added after the low-order 5-term D of xray_sim.hpp, of the strength
// measured on real intensifiers (issue 12: one homography leaves about 2 px rms, the
// 5-term model about 0.5 px, a degree-7 polynomial about 0.2). Off by default.
// docs/detection.md, "Dewarp plate", gives the figures it was tuned to.
#pragma once

#include <Eigen/Core>

namespace carm::fit {

// The field is a sum of kModes plane waves about a centre c that is off the image centre,
// less its value and slope at the image centre o:
//   w(y) = sum_m a_m (cos t_m, sin t_m) sin(w_m . (y - c) / scale + phi_m),
//   delta(y) = w(y) - w(o) - dw/dy(o) (y - o),
// with |w_m| <= 3.2 rad per scale (about half a wavelength across the field), so it is
// smooth at the 15 px pitch of a dewarp plate and of low order over the field. A shift or
// a linear map at the centre is the principal point's and the focal length's (no dewarp
// can tell them apart), so the distortion is the identity to first order there, as the
// low-order D is at its own centre, 3-4 px away.
struct HighOrderDistortion {
  static constexpr int kModes = 8;
  bool enabled = false;
  double cx = 0, cy = 0;  // the modes' centre, px
  double scale = 1;       // px: half the image's smaller side
  double amplitude_px[kModes] = {};
  double direction_rad[kModes] = {};  // t_m: the displacement's direction
  double wu[kModes] = {}, wv[kModes] = {};  // w_m, rad per scale
  double phase_rad[kModes] = {};
  double ou = 0, ov = 0;                           // o, px
  Eigen::Vector2d w0 = Eigen::Vector2d::Zero();     // w(o), px
  Eigen::Matrix2d J0 = Eigen::Matrix2d::Zero();     // dw/dy(o)
};

// delta(y) and d delta / dy at an image point y (px).
Eigen::Vector2d high_order_displacement(const HighOrderDistortion& h, const Eigen::Vector2d& y);
Eigen::Matrix2d high_order_jacobian(const HighOrderDistortion& h, const Eigen::Vector2d& y);

// The field of one view (alpha, beta in degrees; width x height px). A fixed set of modes
// whose phases, amplitudes and centre drift smoothly with sin(alpha) and sin(beta) (the
// Earth's field as the C-arm turns); the centre is 60..100 px off the image centre.
HighOrderDistortion high_order_for_view(double alpha_deg, double beta_deg, int width, int height);

}  // namespace carm::fit
