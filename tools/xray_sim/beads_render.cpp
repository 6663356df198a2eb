#include "xray_sim/beads_render.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "xray_sim/xray_render.hpp"

namespace carm::fit {

namespace {

constexpr int kBinPx = 16;  // beads binned by their silhouette's pixel box, cells of this size

// The phantom seen from one source: beads binned on a pixel grid by the bounding box of
// their silhouettes, so each sample tests the few beads whose shadow may cover it.
class BeadScene {
 public:
  BeadScene(const BeadPhantom& p, const Mat34& P) : p_(p) {
    cam_.set(detail::normalise_sign(P));
    const Mat34 Pn = detail::normalise_sign(P);
    const BeadMaterial& m = p.material;
    struct Box {
      double u0, v0, u1, v1;
    };
    std::vector<Box> boxes;
    for (const Bead& b : p.beads) {
      const double r = b.diameter_mm / 2;
      Bead_ s;
      s.centre = b.position_mm;
      s.r2 = r * r;
      const bool in_slab = m.substrate_thickness_mm > 0 &&
                           std::abs(b.position_mm.z() - m.substrate_z_mm) <= m.substrate_thickness_mm / 2 &&
                           std::abs(b.position_mm.x()) <= m.substrate_width_mm / 2 &&
                           std::abs(b.position_mm.y()) <= m.substrate_height_mm / 2;
      s.in_slab = in_slab;
      beads_.push_back(s);
      // The silhouette lies inside the projection of the bead's bounding cube.
      Box bx{1e300, 1e300, -1e300, -1e300};
      for (int k = 0; k < 8; ++k) {
        const Eigen::Vector3d X = b.position_mm + r * Eigen::Vector3d(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1);
        const Eigen::Vector3d h = Pn.leftCols<3>() * X + Pn.col(3);
        if (!(h.z() > 0))
          throw std::invalid_argument("x-ray render: bead " + std::to_string(b.id) +
                                      " is not in front of the source");
        bx.u0 = std::min(bx.u0, h.x() / h.z()), bx.u1 = std::max(bx.u1, h.x() / h.z());
        bx.v0 = std::min(bx.v0, h.y() / h.z()), bx.v1 = std::max(bx.v1, h.y() / h.z());
      }
      boxes.push_back(bx);
    }
    u0_ = 1e300, v0_ = 1e300;
    double u1 = -1e300, v1 = -1e300;
    for (const Box& b : boxes)
      u0_ = std::min(u0_, b.u0), v0_ = std::min(v0_, b.v0), u1 = std::max(u1, b.u1), v1 = std::max(v1, b.v1);
    // Bins over the beads' extent only, capped (a bead seen almost edge-on from the source
    // has a huge box; it then lands in many bins, which stays correct).
    nx_ = std::clamp(int((u1 - u0_) / kBinPx) + 1, 1, 4096);
    ny_ = std::clamp(int((v1 - v0_) / kBinPx) + 1, 1, 4096);
    bin_u_ = std::max(1e-9, (u1 - u0_) / nx_), bin_v_ = std::max(1e-9, (v1 - v0_) / ny_);
    bins_.resize(size_t(nx_) * ny_);
    for (size_t i = 0; i < boxes.size(); ++i) {
      const int ia = cell(boxes[i].u0, u0_, bin_u_, nx_), ib = cell(boxes[i].u1, u0_, bin_u_, nx_);
      const int ja = cell(boxes[i].v0, v0_, bin_v_, ny_), jb = cell(boxes[i].v1, v0_, bin_v_, ny_);
      for (int j = ja; j <= jb; ++j)
        for (int k = ia; k <= ib; ++k) bins_[size_t(j) * nx_ + k].push_back(int(i));
    }
  }

  double integral(double u, double v) const {
    const Eigen::Vector3d d = cam_.direction(u, v);
    const BeadMaterial& m = p_.material;
    double acc = 0;
    // The slab's stretch [slab_t0, slab_t1] of the ray (distance from the source).
    bool has_slab = false;
    double slab_t0 = 0, slab_t1 = 0;
    if (m.substrate_thickness_mm > 0 && std::abs(d.z()) > 1e-12) {
      const double t = (m.substrate_z_mm - cam_.C.z()) / d.z();
      const Eigen::Vector3d X = cam_.C + t * d;
      if (t > 0 && std::abs(X.x()) <= m.substrate_width_mm / 2 &&
          std::abs(X.y()) <= m.substrate_height_mm / 2) {
        const double half = 0.5 * m.substrate_thickness_mm / std::abs(d.z());
        has_slab = true;
        slab_t0 = t - half, slab_t1 = t + half;
        acc += m.substrate_mu_per_mm * 2 * half;
      }
    }
    if (u < u0_ || v < v0_) return acc;
    const int k = int((u - u0_) / bin_u_), j = int((v - v0_) / bin_v_);
    if (k >= nx_ || j >= ny_) return acc;
    for (int i : bins_[size_t(j) * nx_ + k]) {
      const Bead_& b = beads_[size_t(i)];
      // Distance of the centre from the ray, as |q x d| (no cancellation at long range).
      const Eigen::Vector3d q = b.centre - cam_.C;
      const double dist2 = q.cross(d).squaredNorm();
      const double tc = q.dot(d);
      if (!(dist2 < b.r2 && tc > 0)) continue;
      const double half = std::sqrt(b.r2 - dist2);
      acc += m.bead_mu_per_mm * 2 * half;
      if (b.in_slab && has_slab) {
        const double overlap = std::min(tc + half, slab_t1) - std::max(tc - half, slab_t0);
        if (overlap > 0) acc -= m.substrate_mu_per_mm * overlap;
      }
    }
    return acc;
  }

 private:
  struct Bead_ {
    Eigen::Vector3d centre;
    double r2;
    bool in_slab;  // inside the substrate's outline: displaces it where the two overlap
  };
  static int cell(double x, double x0, double bin, int n) {
    return std::clamp(int((x - x0) / bin), 0, n - 1);
  }
  const BeadPhantom& p_;
  detail::Camera cam_;
  std::vector<Bead_> beads_;
  double u0_ = 0, v0_ = 0, bin_u_ = 1, bin_v_ = 1;
  int nx_ = 1, ny_ = 1;
  std::vector<std::vector<int>> bins_;
};

}  // namespace

cv::Mat render_beads(const BeadPhantom& phantom, const Mat34& P, const XrayOptions& opt) {
  opt.validate();
  const BeadScene scene(phantom, P);
  return detail::render_line_integrals([&](double u, double v) { return scene.integral(u, v); },
                                       opt);
}

double beads_line_integral(const BeadPhantom& phantom, const Mat34& P, double u, double v) {
  return BeadScene(phantom, P).integral(u, v);
}

}  // namespace carm::fit
