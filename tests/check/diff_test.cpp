// carm-diff's computation: a model against itself, against known perturbations, and the
// refusals.
#include "model_diff.hpp"
#include "sim_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace carm::fit {
namespace {

using test::exact_model;
using test::flat_carm;
using test::write_model;

std::string temp(const std::string& name) { return ::testing::TempDir() + "carm_diff_" + name; }

DiffOptions small_grid(bool align) {
  DiffOptions o;
  o.n_alpha = o.n_beta = 5;
  o.align = align;
  return o;
}

TEST(Diff, AModelAgainstItselfIsZero) {
  const ModelFile a(write_model(exact_model(flat_carm()), temp("a.carm")));
  for (bool align : {false, true}) {
    const ModelDiff d = diff_models(a, a, small_grid(align));
    EXPECT_EQ(d.n_cells, 5u * 5u * 3u);
    EXPECT_LT(d.max_px, 1e-6) << "align " << align;
  }
}

TEST(Diff, APrincipalPointShiftIsThatShiftEverywhere) {
  const Model m = exact_model(flat_carm());
  Model shifted = m;
  shifted.u0_poly.coef[0] += 0.3;
  shifted.v0_poly.coef[0] -= 0.4;  // 0.5 px in all
  const ModelFile a(write_model(m, temp("pp_a.carm"))), b(write_model(shifted, temp("pp_b.carm")));
  const ModelDiff d = diff_models(a, b, small_grid(false));
  EXPECT_NEAR(d.max_px, 0.5, 1e-9);
  EXPECT_NEAR(d.mean_px, 0.5, 1e-9);
  for (const DiffSheet& s : d.sheets)
    for (const DiffCell& c : s.cells) EXPECT_NEAR(c.mean_px, 0.5, 1e-9);
  // mm at the isocentre: 0.5 px * d / f, d the source-isocentre distance (~760 mm).
  EXPECT_NEAR(d.max_mm, 0.5 * 760 / (900 + 4.5) * 0.4, 0.005);
}

TEST(Diff, AnotherPlacementOfTheWorldIsAlignedAway) {
  const Model m = exact_model(flat_carm());
  Model moved = m;  // the same C-arm calibrated with the board 30 mm away and turned 5 deg
  const Mat3 turn = Eigen::AngleAxisd(5 * M_PI / 180, Vec3(0.2, 0.3, 1).normalized()).toRotationMatrix();
  moved.kin.E0_R = turn * m.kin.E0_R;
  moved.kin.E0_t = turn * m.kin.E0_t + Vec3(30, -10, 5);
  const ModelFile a(write_model(m, temp("w_a.carm"))), b(write_model(moved, temp("w_b.carm")));
  EXPECT_GT(diff_models(a, b, small_grid(false)).max_px, 20.0);
  const ModelDiff d = diff_models(a, b, small_grid(true));
  EXPECT_LT(d.max_px, 1e-4);
  // The alignment found is the world change: X_b = E0_b E0_a^-1 X_a.
  EXPECT_LT((d.a_to_b.R - moved.kin.E0_R * m.kin.E0_R.transpose()).norm(), 1e-6);
}

TEST(Diff, AnAxisShiftIsLargestAtTheEndsOfAlpha) {
  const Model m = exact_model(flat_carm());
  Model off = m;
  off.kin.p.x() += 1.0;  // the alpha axis 1 mm sideways: views rotate about another line
  const ModelFile a(write_model(m, temp("ax_a.carm"))), b(write_model(off, temp("ax_b.carm")));
  const ModelDiff d = diff_models(a, b, small_grid(false));
  // At alpha 0 the two chains coincide up to the axis' own offset; the difference grows
  // with |alpha| (about 2 sin(alpha/2) mm of displacement).
  EXPECT_NEAR(std::fabs(d.worst.alpha_deg), 40.0, 1e-9);
  double at_zero = 0;
  for (const DiffCell& c : d.sheets[0].cells)
    if (c.alpha_deg == 0) at_zero = std::max(at_zero, c.max_px);
  EXPECT_LT(at_zero, 0.05 * d.max_px);
}

TEST(Diff, RefusesOtherImageSizesAndDisjointDomains) {
  const Model m = exact_model(flat_carm());
  Model other = m;
  other.image_width = 512;
  const ModelFile a(write_model(m, temp("r_a.carm"))), b(write_model(other, temp("r_b.carm")));
  try {
    diff_models(a, b, small_grid(true));
    FAIL();
  } catch (const DiffRefusal& e) {
    EXPECT_NE(std::string(e.what()).find("different image sizes"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("512 x 1024"), std::string::npos) << e.what();
  }
  Model far = m;
  far.domain.sid_min_mm = 1300;
  far.domain.sid_max_mm = 1400;
  test::set_domain_views(&far, 1350);
  const ModelFile c(write_model(far, temp("r_c.carm")));
  try {
    diff_models(a, c, small_grid(true));
    FAIL();
  } catch (const DiffRefusal& e) {
    EXPECT_NE(std::string(e.what()).find("no common domain"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("SID"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace carm::fit
