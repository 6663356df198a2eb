// The bead renderer against computations it did not make: the line integral by marching
// along a ray found independently from P (its null space and pseudo-inverse), and the
// rendered image's beads found by the blob detector where the projection puts them.
#include "xray_sim/beads_render.hpp"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>

#include "detect/blobs.hpp"
#include "sim/sim.hpp"

using namespace carm::fit;

namespace {

constexpr double kMarchStepMm = 2e-4;
// A march of step h finds each boundary to within h: chord error <= 2 h per sphere.
constexpr double kMarchTolerance = 4 * kMarchStepMm * 0.16;

// mu * length along the ray through (u, v), by marching from the source in steps of
// kMarchStepMm over the stretch where anything lies.
double marched_integral(const BeadPhantom& p, const Mat34& P, double u, double v) {
  Eigen::JacobiSVD<Eigen::Matrix<double, 3, 4>> svd(P, Eigen::ComputeFullV);
  Eigen::Vector4d Ch = svd.matrixV().col(3);
  const Eigen::Vector3d C = Ch.head<3>() / Ch.w();
  // A point on the ray: the pseudo-inverse's preimage of (u, v, 1).
  const Eigen::Matrix<double, 4, 3> Pp = P.transpose() * (P * P.transpose()).inverse();
  const Eigen::Vector4d Xh = Pp * Eigen::Vector3d(u, v, 1);
  Eigen::Vector3d d = (Xh.head<3>() / Xh.w() - C).normalized();
  // The direction that points towards the phantom (both preimages lie on the ray's line).
  if (d.dot(-C) < 0) d = -d;
  const BeadMaterial& m = p.material;
  // Everything lies within 15 mm of the slab's mid-plane: march over that stretch only.
  const double tc = (m.substrate_z_mm - C.z()) / d.z(), reach = 15 / std::abs(d.z());
  const double t0 = tc - reach, t1 = tc + reach;
  double acc = 0;
  for (double t = t0; t < t1; t += kMarchStepMm) {
    const Eigen::Vector3d X = C + (t + kMarchStepMm / 2) * d;
    double mu = 0;
    const bool in_slab = std::abs(X.z() - m.substrate_z_mm) <= m.substrate_thickness_mm / 2 &&
                         std::abs(X.x()) <= m.substrate_width_mm / 2 &&
                         std::abs(X.y()) <= m.substrate_height_mm / 2;
    if (in_slab) mu = m.substrate_mu_per_mm;
    for (const Bead& b : p.beads)
      if ((X - b.position_mm).norm() < b.diameter_mm / 2) mu = m.bead_mu_per_mm;
    acc += mu * kMarchStepMm;
  }
  return acc;
}

}  // namespace

TEST(BeadsRender, ChordIntegralMatchesAMarchAlongTheRay) {
  BeadPhantom p = builtin_sphere_plate(true);
  p.material.substrate_thickness_mm = 4;
  p.material.substrate_width_mm = p.material.substrate_height_mm = 1000;  // no outline edge
  const SimCarm carm = default_carm();
  for (const auto& [alpha, beta] : {std::pair{0.0, 0.0}, std::pair{35.0, -20.0}}) {
    const Mat34 P = carm.P(alpha, beta, 1000);
    for (const Bead& b : p.beads) {
      if (b.id % 6 != 1) continue;  // a few beads, the marker among them
      Eigen::Vector2d c;
      ASSERT_TRUE(project(P, b.position_mm, &c));
      // Rays through the centre, half-way out and near the silhouette's edge.
      for (const double du : {0.0, 1.7, 3.3, 20.0}) {
        const double fast = beads_line_integral(p, P, c.x() + du, c.y() + 0.4);
        const double marched = marched_integral(p, P, c.x() + du, c.y() + 0.4);
        EXPECT_NEAR(fast, marched, kMarchTolerance)
            << "bead " << b.id << " at alpha " << alpha << ", du " << du;
      }
    }
  }
}

TEST(BeadsRender, RenderedBeadsAreDetectedWhereTheyProject) {
  const BeadPhantom p = builtin_sphere_plate(true);
  const Mat34 P = default_carm().P(20, -15, 1000);
  XrayOptions o;
  o.photons = 20000;
  const cv::Mat img = render_beads(p, P, o);
  const BlobDetection d = detect_blobs(img, BlobOptions());
  ASSERT_EQ(d.blobs.size(), 25u);
  EXPECT_TRUE(d.dark);
  double worst = 0;
  for (const Bead& b : p.beads) {
    Eigen::Vector2d c;
    ASSERT_TRUE(project(P, b.position_mm, &c));
    double best = 1e9;
    for (const Blob& bl : d.blobs) best = std::min(best, std::hypot(bl.u - c.x(), bl.v - c.y()));
    worst = std::max(worst, best);
  }
  // The sphere's shadow centre sits off the projected centre by a perspective offset of
  // well under 0.05 px here (bench/detect/bench_plates.cpp measures it).
  EXPECT_LT(worst, 0.15);
  // The marker reads larger.
  double big = 0;
  for (const Blob& bl : d.blobs) big = std::max(big, bl.diameter_px);
  int n_big = 0;
  for (const Blob& bl : d.blobs) n_big += bl.diameter_px > 0.8 * big;
  EXPECT_EQ(n_big, 1);
}

TEST(BeadsRender, RefusesABeadBehindTheSource) {
  BeadPhantom p = builtin_sphere_plate(false);
  const Mat34 P = default_carm().P(0, 0, 1000);
  Eigen::Vector2d c;
  ASSERT_TRUE(project(P, p.beads[0].position_mm, &c));
  // Move a bead far behind the source along the beam axis.
  Eigen::JacobiSVD<Eigen::Matrix<double, 3, 4>> svd(P, Eigen::ComputeFullV);
  const Eigen::Vector4d Ch = svd.matrixV().col(3);
  p.beads[0].position_mm = 3 * (Ch.head<3>() / Ch.w());
  EXPECT_THROW(beads_line_integral(p, P, c.x(), c.y()), std::invalid_argument);
}
