// The default 3-D bead phantom's design claims (board/bead_volume): anchors told apart by
// size, depth spread, and no two bead images overlapping on the simulator's C-arms.
#include "board/bead_volume.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <map>

#include "sim/sim.hpp"

namespace carm::fit {
namespace {

TEST(BeadPhantom3d, DefaultDesignHasAnchorsDepthAndNoOverlaps) {
  const BeadPhantom ph = default_volume_phantom();
  ASSERT_EQ(ph.layout, BeadLayout::Volume);
  ASSERT_EQ(ph.beads.size(), 18u);
  int anchors = 0;
  std::map<double, int> sizes;
  for (const Bead& b : ph.beads) anchors += b.anchor, ++sizes[b.diameter_mm];
  EXPECT_EQ(anchors, 2);
  EXPECT_EQ(sizes.size(), 3u) << "anchors told apart by size: 2, 4 and 6 mm";
  EXPECT_NO_THROW(validate_beads(ph, "default_volume_phantom"));
  // Depth spread: the read-out check needs the smallest principal spread >= 0.1 of the largest.
  Vec3 c = Vec3::Zero();
  for (const Bead& b : ph.beads) c += b.position_mm;
  c /= double(ph.beads.size());
  Mat3 S = Mat3::Zero();
  for (const Bead& b : ph.beads) S += (b.position_mm - c) * (b.position_mm - c).transpose();
  const Vec3 ev = Eigen::SelfAdjointEigenSolver<Mat3>(S).eigenvalues();
  EXPECT_GT(std::sqrt(ev(0) / ev(2)), 0.25);
  // No two beads within r1 + r2 + 8 px, every bead inside the image, over the paper's grid
  // and its held-out grid on the default and five random C-arms; the same figure over a
  // wider grid (alpha +-40, beta +-50: up to 61 degrees off the frontal beam, beyond the
  // design's 60-degree cone) is printed, not asserted.
  auto worst_gap = [&](const std::vector<Orientation>& grid, int* outside, Orientation* where) {
    double worst = 1e9;
    for (int seed = 0; seed < 6; ++seed) {
      const SimCarm carm = seed == 0 ? default_carm() : random_carm(std::uint64_t(seed));
      for (const Orientation& o : grid) {
        const Mat34 P = carm.P(o.alpha_deg, o.beta_deg, 1000);
        std::vector<Eigen::Vector2d> uv;
        std::vector<double> r;
        for (const Bead& bd : ph.beads) {
          const Eigen::Vector3d x = P * bd.position_mm.homogeneous();
          uv.emplace_back(x.x() / x.z(), x.y() / x.z());
          r.push_back(0.5 * bd.diameter_mm * carm.f(1000) / x.z());
          *outside += uv.back().x() < 20 || uv.back().y() < 20 || uv.back().x() > carm.width - 21 ||
                      uv.back().y() > carm.height - 21;
        }
        for (std::size_t i = 0; i < uv.size(); ++i)
          for (std::size_t j = i + 1; j < uv.size(); ++j)
            if ((uv[i] - uv[j]).norm() - r[i] - r[j] < worst)
              worst = (uv[i] - uv[j]).norm() - r[i] - r[j], *where = o;
      }
    }
    return worst;
  };
  std::vector<Orientation> paper = paper_grid(), wide;
  for (const Orientation& o : paper_holdout_grid()) paper.push_back(o);
  for (double a = -40; a <= 40; a += 5)
    for (double b = -50; b <= 50; b += 5) wide.push_back({a, b});
  int outside = 0, outside_wide = 0;
  Orientation at, at_wide;
  const double gap = worst_gap(paper, &outside, &at),
               gap_wide = worst_gap(wide, &outside_wide, &at_wide);
  std::printf(
      "default 3-D phantom: smallest gap between two bead images %.1f px over the paper's "
      "grids (at %g, %g), %.1f px over alpha +-40, beta +-50 (at %g, %g)\n",
      gap, at.alpha_deg, at.beta_deg, gap_wide, at_wide.alpha_deg, at_wide.beta_deg);
  EXPECT_GT(gap, 8.0);
  EXPECT_EQ(outside, 0);
}

}  // namespace
}  // namespace carm::fit
