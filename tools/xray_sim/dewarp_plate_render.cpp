#include "xray_sim/dewarp_plate_render.hpp"

#include "xray_sim/xray_render.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace carm::fit {

Eigen::Vector2d plate_undistorted_px(const PlateMount& m, int width, int height,
                                     const Eigen::Vector2d& x) {
  const double c = std::cos(m.rotation_rad), s = std::sin(m.rotation_rad);
  return Eigen::Vector2d(0.5 * (width - 1), 0.5 * (height - 1)) + m.offset_px +
         m.px_per_mm * Eigen::Vector2d(c * x.x() - s * x.y(), s * x.x() + c * x.y());
}

std::vector<PlateHoleImage> plate_hole_images(const DewarpPlate& plate, const PlateMount& m,
                                              const Intensifier& ii, int W, int H,
                                              double margin_px) {
  std::vector<PlateHoleImage> out;
  for (const PlateHole& h : plate_holes(plate)) {
    PlateHoleImage o;
    o.i = h.i, o.j = h.j, o.xy_mm = h.xy_mm;
    o.undistorted_px = plate_undistorted_px(m, W, H, h.xy_mm);
    o.image_px = ii.enabled ? intensifier_distort(ii, o.undistorted_px) : o.undistorted_px;
    const Eigen::Vector2d c(0.5 * (W - 1), 0.5 * (H - 1));
    const bool inside = ii.enabled ? (o.image_px - c).norm() <= ii.field_radius - margin_px
                                   : (o.image_px.array() >= margin_px).all() &&
                                         o.image_px.x() <= W - 1 - margin_px &&
                                         o.image_px.y() <= H - 1 - margin_px;
    if (inside) out.push_back(o);
  }
  return out;
}

double rms_after_affine(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b,
                        Eigen::Matrix<double, 2, 3>* T) {
  Eigen::MatrixXd A(a.size(), 3), B(a.size(), 2);
  for (size_t k = 0; k < a.size(); ++k) {
    A.row(k) << a[k].x(), a[k].y(), 1;
    B.row(k) = b[k].transpose();
  }
  const Eigen::MatrixXd X = A.colPivHouseholderQr().solve(B);
  if (T) *T = X.transpose();
  return std::sqrt((A * X - B).squaredNorm() / double(std::max<size_t>(a.size(), 1)));
}

cv::Mat render_dewarp_plate(const DewarpPlate& plate, const PlateMount& m, const XrayOptions& opt) {
  opt.validate();
  validate_dewarp_plate(plate, "dewarp plate");
  const int W = opt.width, H = opt.height;
  // Holes binned by their undistorted position, one pitch per cell.
  const double cell = plate.pitch_mm * m.px_per_mm;
  const double r2 = std::pow(0.5 * plate.hole_diameter_mm * m.px_per_mm, 2);
  std::unordered_map<long long, std::vector<Eigen::Vector2d>> bins;
  auto key = [](long long a, long long b) {  // unsigned: negative indices are not shifted
    return (long long)((unsigned long long)a << 32 ^ ((unsigned long long)b & 0xffffffffull));
  };
  for (const PlateHole& h : plate_holes(plate)) {
    const Eigen::Vector2d p = plate_undistorted_px(m, W, H, h.xy_mm);
    bins[key((long long)std::floor(p.x() / cell), (long long)std::floor(p.y() / cell))].push_back(p);
  }
  // Along the ray: a hole's column has no plate (holes) or a bead's chord (beads); the
  // plate's edge (radius) is not drawn: it is larger than the field.
  const double mu = plate.mu_per_mm;
  const double plate_mu_l = plate.beads ? 0.0 : mu * plate.thickness_mm;
  auto line_integral = [&](const Eigen::Vector2d& p) {
    const long long cu = (long long)std::floor(p.x() / cell), cv_ = (long long)std::floor(p.y() / cell);
    for (long long b = cv_ - 1; b <= cv_ + 1; ++b)
      for (long long a = cu - 1; a <= cu + 1; ++a) {
        const auto it = bins.find(key(a, b));
        if (it == bins.end()) continue;
        for (const Eigen::Vector2d& c : it->second) {
          const double d2 = (p - c).squaredNorm();
          if (d2 >= r2) continue;
          // A bead: the chord through a sphere of the hole's diameter (in mm).
          return plate.beads ? mu * 2 * std::sqrt(r2 - d2) / m.px_per_mm : 0.0;
        }
      }
    return plate_mu_l;
  };
  // Everything after the geometry is render_xray's (xray_render.hpp); the plate sits on the
  // intensifier's input, so its line integral is read at the undistorted pixel.
  return detail::render_line_integrals(
      [&](double u, double v) { return line_integral(Eigen::Vector2d(u, v)); }, opt);
}

}  // namespace carm::fit
