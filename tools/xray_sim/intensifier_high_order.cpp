#include "xray_sim/intensifier_high_order.hpp"

#include <algorithm>
#include <cmath>

#include "geometry/geometry.hpp"  // kDegToRad

namespace carm::fit {

namespace {


// The fixed modes: amplitude (px), displacement direction, wave vector (rad per scale),
// phase. Chosen once by hand so that no one term dominates; high_order_for_view scales and
// shifts them per view.
struct Mode {
  double a, t, wu, wv, phi;
};
constexpr Mode kModes[HighOrderDistortion::kModes] = {
    {0.90, 0.3, 2.6, 0.9, 0.4},   {0.80, 1.9, -1.1, 2.8, 1.3}, {0.70, 2.8, 3.0, -1.2, 2.1},
    {0.60, 4.1, 0.6, -3.1, 0.2},  {0.55, 5.0, -2.2, -2.0, 2.9}, {0.50, 0.9, 1.8, 2.4, 4.0},
    {0.45, 3.5, -2.9, 0.7, 5.1},  {0.40, 2.2, 1.2, -1.6, 3.3}};

// w(y) and dw/dy(y): the modes before the centre's value and slope are taken out.
Eigen::Vector2d waves(const HighOrderDistortion& h, const Eigen::Vector2d& y) {
  const double x = (y.x() - h.cx) / h.scale, z = (y.y() - h.cy) / h.scale;
  Eigen::Vector2d d = Eigen::Vector2d::Zero();
  for (int m = 0; m < HighOrderDistortion::kModes; ++m) {
    const double s = h.amplitude_px[m] * std::sin(h.wu[m] * x + h.wv[m] * z + h.phase_rad[m]);
    d += s * Eigen::Vector2d(std::cos(h.direction_rad[m]), std::sin(h.direction_rad[m]));
  }
  return d;
}

Eigen::Matrix2d waves_jacobian(const HighOrderDistortion& h, const Eigen::Vector2d& y) {
  const double x = (y.x() - h.cx) / h.scale, z = (y.y() - h.cy) / h.scale;
  Eigen::Matrix2d J = Eigen::Matrix2d::Zero();
  for (int m = 0; m < HighOrderDistortion::kModes; ++m) {
    const double c =
        h.amplitude_px[m] * std::cos(h.wu[m] * x + h.wv[m] * z + h.phase_rad[m]) / h.scale;
    const Eigen::Vector2d e(std::cos(h.direction_rad[m]), std::sin(h.direction_rad[m]));
    J += c * e * Eigen::RowVector2d(h.wu[m], h.wv[m]);
  }
  return J;
}

}  // namespace

Eigen::Vector2d high_order_displacement(const HighOrderDistortion& h, const Eigen::Vector2d& y) {
  return waves(h, y) - h.w0 - h.J0 * (y - Eigen::Vector2d(h.ou, h.ov));
}

Eigen::Matrix2d high_order_jacobian(const HighOrderDistortion& h, const Eigen::Vector2d& y) {
  return waves_jacobian(h, y) - h.J0;
}

HighOrderDistortion high_order_for_view(double alpha_deg, double beta_deg, int width, int height) {
  const double sa = std::sin(alpha_deg * kDegToRad), sb = std::sin(beta_deg * kDegToRad);
  HighOrderDistortion h;
  h.enabled = true;
  h.scale = 0.5 * std::min(width, height);
  h.cx = 0.5 * (width - 1) + 60 + 40 * sa;
  h.cy = 0.5 * (height - 1) - 70 + 30 * sb;
  for (int m = 0; m < HighOrderDistortion::kModes; ++m) {
    const Mode& k = kModes[m];
    h.amplitude_px[m] = k.a * (1 + 0.25 * std::sin(m + 1.7 * sa - 1.1 * sb));
    h.direction_rad[m] = k.t + 0.3 * sa - 0.2 * sb;
    h.wu[m] = k.wu;
    h.wv[m] = k.wv;
    h.phase_rad[m] = k.phi + 0.8 * sa + 0.6 * sb * (m % 2 ? 1 : -1);
  }
  h.ou = 0.5 * (width - 1);
  h.ov = 0.5 * (height - 1);
  h.w0 = waves(h, Eigen::Vector2d(h.ou, h.ov));
  h.J0 = waves_jacobian(h, Eigen::Vector2d(h.ou, h.ov));
  return h;
}

}  // namespace carm::fit
