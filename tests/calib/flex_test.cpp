// The flex model end to end against the simulator's gantry that bends under gravity
// (tools/sim/gravity_flex, written independently of the fitter's flex bases): recovery with
// a 3-D phantom, never worse than the rigid model with the planar board, and the rigid
// model kept on a rigid C-arm. Figures measured with these seeds are in the comments.
#include "calib/calibrate.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"

#include <gtest/gtest.h>

namespace carm::fit {
namespace {

struct SimRun {
  Dataset data;
  SimTruth truth;
};

SimRun simulate_run(const SimCarm& carm, bool lattice) {
  SimOptions so;
  so.seed = 2026;
  so.noise_px = 0.1;
  if (lattice) {
    so.phantom = lattice_phantom(Vec3::Zero(), 7, 25.0);  // sees all 11 camera DOF
    so.phantom_name = "lattice-7x7x7-25mm";
  }
  SimRun r;
  r.data = simulate(carm, so, &r.truth);
  return r;
}

// Error at the paper's held-out orientations (section 4.2) at SID 1000, on the truth
// lattice around the true central rays.
TruthSummary heldout_error(const FitResult& fit, const SimCarm& carm, const SimTruth& truth) {
  std::vector<Ray> rays;
  for (const SimViewTruth& v : truth.views) rays.push_back(central_ray(v.P));
  const std::vector<Vec3> lattice = lattice_around(rays_centre(rays), 100.0, 5);
  std::vector<ViewKey> at;
  for (const Orientation& o : paper_holdout_grid()) at.push_back({o.alpha_deg, o.beta_deg, 1000});
  return model_truth_error(fit.model, at,
                           [&](double a, double b, double s) { return carm.P(a, b, s); }, lattice);
}

FitResult fit(const Dataset& d, ModelKind kind) {
  FitOptions fo;
  fo.kind = kind;
  fo.accept_poor_fit = true;  // M2 on a bending gantry leaves 0.55 px: judged here, not gated
  return calibrate(d, fo);
}

TEST(Flex, RecoversABendingGantryWithA3DPhantom) {
  const SimCarm carm = default_flex_carm();
  const SimRun run = simulate_run(carm, true);
  const FitResult flex = fit(run.data, ModelKind::Flex);
  const FitResult m2 = fit(run.data, ModelKind::M2);
  ASSERT_EQ(flex.model.kind, ModelKind::Flex);
  const TruthSummary ef = heldout_error(flex, carm, run.truth);
  const TruthSummary e2 = heldout_error(m2, carm, run.truth);
  std::printf("  held-out mean: flex %.4f px, m2 %.4f px; fit rms flex %.4f px\n", ef.mean_px,
              e2.mean_px, flex.rms_px);
  // Measured: flex 0.0135 px (max 0.095), m2 0.528 px; residual rms 0.143 px (noise 0.1 per
  // axis = 0.141 px).
  EXPECT_LT(ef.mean_px, 0.03);
  EXPECT_LT(ef.mean_px, e2.mean_px / 10);
  EXPECT_LT(flex.rms_px, 0.15);
  bool chosen = false;
  for (const FlexCvRow& r : flex.flex_cv) chosen = chosen || (r.chosen && r.n_params > 0);
  EXPECT_TRUE(chosen) << "the report must mark the chosen flex candidate";
}

// The planar board sees 8 of each view's 11 camera DOF: smooth flex terms reproduce the
// board's points to the noise, but not the 3-D camera (docs/model.md "Flex"), so with a
// planar phantom only constant aspect and skew are tried, and here they gain nothing: the
// rigid model is kept, never worse at held-out orientations.
TEST(Flex, WithThePlanarBoardNeverWorseThanTheRigidModel) {
  const SimCarm carm = default_flex_carm();
  const SimRun run = simulate_run(carm, false);
  const FitResult flex = fit(run.data, ModelKind::Flex);
  const FitResult m2 = fit(run.data, ModelKind::M2);
  const TruthSummary ef = heldout_error(flex, carm, run.truth);
  const TruthSummary e2 = heldout_error(m2, carm, run.truth);
  std::printf("  held-out mean: flex (%s) %.4f px, m2 %.4f px; fit rms flex %.4f, m2 %.4f px\n",
              model_kind_name(flex.model.kind), ef.mean_px, e2.mean_px, flex.rms_px, m2.rms_px);
  // Measured: m2 kept, 0.795 px (smooth flex terms: 0.738 px at held-out views while the
  // board's points fit to 0.142 px rms; on the real Artis board they reached 2-17 px).
  EXPECT_LE(ef.mean_px, e2.mean_px + 1e-9);
  bool said = false;
  for (const std::string& n : flex.notes) said = said || n.find("the phantom is planar") != std::string::npos;
  EXPECT_TRUE(said) << "the fit must say why it tries only constant aspect and skew";
}

// On a rigid C-arm no flex candidate gains 1 % at held-out orientations: the default
// (no --model) keeps the rigid model and says why.
TEST(Flex, ARigidCarmKeepsTheRigidModel) {
  const SimCarm carm = default_carm();
  const SimRun run = simulate_run(carm, false);
  const FitResult r = calibrate(run.data, FitOptions{});
  EXPECT_EQ(r.model.kind, ModelKind::M2);
  ASSERT_FALSE(r.flex_cv.empty());
  EXPECT_TRUE(r.flex_cv.front().chosen);
  EXPECT_EQ(r.flex_cv.front().candidate, "m2");
  bool said = false;
  for (const std::string& n : r.notes) said = said || n.find("model m2 kept") != std::string::npos;
  EXPECT_TRUE(said);
}

}  // namespace
}  // namespace carm::fit
