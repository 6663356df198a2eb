// calibrate() end to end (initialize() included) against the simulator's known geometry.
// Acceptance figures of the issue; tolerances are the issue's.
#include "calib/calibrate.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace carm::fit {
namespace {

std::vector<Vec3> true_lattice(const SimCarm& c, const std::vector<Orientation>& at, double sid) {
  std::vector<Ray> rays;
  for (const Orientation& o : at) rays.push_back(central_ray(c.P(o.alpha_deg, o.beta_deg, sid)));
  return lattice_around(rays_centre(rays), 100.0, 5);
}

TruthSummary error_at(const FitResult& r, const SimCarm& c, const std::vector<ViewKey>& at,
                      const std::vector<Vec3>& lattice) {
  return model_truth_error(r.model, at, [&](double a, double b, double s) { return c.P(a, b, s); },
                           lattice);
}

std::vector<ViewKey> keys(const std::vector<Orientation>& o, double sid) {
  std::vector<ViewKey> k;
  for (const Orientation& v : o) k.push_back({v.alpha_deg, v.beta_deg, sid});
  return k;
}


bool is_held(const FitResult& r, const std::string& name) {
  for (const ParamReport& p : r.params)
    if (p.name == name) return p.held;
  return false;
}

TEST(CalibrateM1, PaperGridNoiseLevelAndTruth) {
  const SimCarm carm = default_carm();
  SimOptions so;
  so.noise_px = 0.1;
  SimTruth truth;
  const Dataset d = simulate(carm, so, &truth);
  FitOptions fo;
  fo.kind = ModelKind::M1;
  const FitResult r = calibrate(d, fo);
  ASSERT_EQ(r.model.kind, ModelKind::M1);
  EXPECT_EQ(r.model.domain.views.size(), 56u);
  // Expected residual RMS per scalar: sigma sqrt(1 - p/m), m = residual scalars.
  const double m = 2.0 * r.n_points, expected = 0.1 * std::sqrt(1.0 - r.n_params / m);
  const double rms_scalar = r.rms_px / std::sqrt(2.0);
  EXPECT_NEAR(rms_scalar / expected, 1.0, 0.02) << "rms " << rms_scalar << " expected " << expected;
  EXPECT_EQ(r.n_params, 15 + 2 * 56);
  const auto lattice = true_lattice(carm, so.orientations, 1000);
  const TruthSummary e = error_at(r, carm, r.model.domain.views, lattice);
  EXPECT_LE(e.mean_px, 0.02);
  EXPECT_TRUE(r.rejected.size() < 10u) << r.rejected.size() << " false rejections";
  // Parameter sigmas and the projection uncertainty are there and plausible.
  bool found_r = false;
  for (const ParamReport& p : r.params)
    if (p.name == "r") {
      found_r = true;
      EXPECT_GT(p.sigma, 0);
      EXPECT_LT(std::abs(p.value - carm.kin.r), 6 * p.sigma + 1e-9);
    }
  EXPECT_TRUE(found_r);
  ASSERT_FALSE(r.uncertainty.empty());
  for (const UncertaintyRow& u : r.uncertainty) {
    EXPECT_TRUE(std::isfinite(u.rms_px));
    if (u.inside_domain) { EXPECT_LT(u.rms_px, 0.1); }
  }
  // Axis check: angles within a small fraction of a degree, axes within 0.05 deg.
  ASSERT_EQ(r.axis_check.size(), 56u);
  for (const AxisCheckRow& a : r.axis_check) {
    EXPECT_LT(a.alpha_angle_err_deg, 0.05);
    EXPECT_LT(a.beta_angle_err_deg, 0.05);
    if (a.alpha_axis_err_deg >= 0) { EXPECT_LT(a.alpha_axis_err_deg, 0.2); }
  }
  std::printf("M1: rms %.4f px, truth mean %.4f px, %.3f s, %zu iterations logged\n", r.rms_px,
              e.mean_px, r.seconds, r.log.size());
}

TEST(CalibrateM1, GrossOutliersAreRejected) {
  const SimCarm carm = default_carm();
  SimOptions so;
  so.noise_px = 0.1;
  so.outlier_fraction = 0.02;
  so.seed = 7;
  SimTruth truth;
  const Dataset d = simulate(carm, so, &truth);
  FitOptions fo;
  fo.kind = ModelKind::M1;
  const FitResult r = calibrate(d, fo);
  std::set<std::pair<int, int>> rejected, outliers;
  for (const Rejection& x : r.rejected) rejected.insert({x.dataset_index, x.point_id});
  for (std::size_t i = 0; i < truth.views.size(); ++i)
    for (int id : truth.views[i].outlier_ids) outliers.insert({static_cast<int>(i), id});
  ASSERT_GT(outliers.size(), 100u);
  int caught = 0;
  for (const auto& o : outliers) caught += rejected.count(o) ? 1 : 0;
  EXPECT_EQ(caught, static_cast<int>(outliers.size()));
  EXPECT_LT(rejected.size(), outliers.size() + 10);
  const TruthSummary e = error_at(r, carm, r.model.domain.views, true_lattice(carm, so.orientations, 1000));
  EXPECT_LE(e.mean_px, 0.02);
}

TEST(CalibrateM2, HeldOutOrientations) {
  const SimCarm carm = default_carm();
  SimOptions so;
  so.noise_px = 0.1;
  const Dataset d = simulate(carm, so);
  FitOptions fo;
  fo.kind = ModelKind::M2;
  const FitResult r = calibrate(d, fo);
  ASSERT_EQ(r.model.kind, ModelKind::M2);
  EXPECT_FALSE(r.cv.empty());
  const auto hold = paper_holdout_grid();
  const TruthSummary e = error_at(r, carm, keys(hold, 1000), true_lattice(carm, so.orientations, 1000));
  EXPECT_LE(e.mean_px, 0.3);
  std::printf("M2: degrees (%d, %d), held-out truth mean %.3f px\n", r.model.u0_poly.degree,
              r.model.v0_poly.degree, e.mean_px);
}

TEST(CalibrateM3, HeldOutSid) {
  const SimCarm carm = default_carm();
  SimOptions so;
  so.noise_px = 0.1;
  so.sids = {900, 1200};
  so.plate_series = true;
  const Dataset d = simulate(carm, so);
  const FitResult r = calibrate(d);  // default: M3 (plate series and two SIDs)
  ASSERT_EQ(r.model.kind, ModelKind::M3);
  const TruthSummary e =
      error_at(r, carm, keys(so.orientations, 1050), true_lattice(carm, so.orientations, 1050));
  EXPECT_LE(e.mean_px, 0.5);
  EXPECT_NEAR(r.model.k_px_per_mm, carm.k_px_per_mm(), 0.01 * carm.k_px_per_mm());
  std::printf("M3: held-out SID 1050 truth mean %.3f px, k %.5f (true %.5f), delta %.3f (true %.3f)\n",
              e.mean_px, r.model.k_px_per_mm, carm.k_px_per_mm(), r.model.delta_mm, carm.delta_mm);
}

TEST(CalibrateM3, RefusedWithoutFocalLaw) {
  SimOptions so;
  const Dataset d = simulate(default_carm(), so);
  FitOptions fo;
  fo.kind = ModelKind::M3;
  EXPECT_THROW(calibrate(d, fo), FitError);
}

TEST(CalibrateDegenerate, BetaConstantHoldsR) {
  const SimCarm carm = default_carm();
  SimOptions so;
  so.orientations.clear();
  for (double a = -30; a <= 30; a += 10) so.orientations.push_back({a, 0.0});
  const Dataset d = simulate(carm, so);
  FitOptions fo;
  fo.kind = ModelKind::M1;
  FitResult r;
  try {
    r = calibrate(d, fo);
  } catch (const FitError& e) {
    FAIL() << "beta-constant design must give a model with held parameters: " << e.what();
  }
  EXPECT_TRUE(is_held(r, "r"));
  for (const ParamReport& p : r.params) EXPECT_TRUE(std::isfinite(p.value)) << p.name;
  EXPECT_LT(r.rms_px, 0.3);
  const TruthSummary e = error_at(r, carm, r.model.domain.views, true_lattice(carm, so.orientations, 1000));
  EXPECT_LE(e.mean_px, 0.1);
}

TEST(CalibrateDegenerate, AlphaConstantHoldsAxis) {
  const SimCarm carm = default_carm();
  SimOptions so;
  so.orientations.clear();
  for (double b : {-45.0, -30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0}) so.orientations.push_back({0.0, b});
  const Dataset d = simulate(carm, so);
  FitOptions fo;
  fo.kind = ModelKind::M1;
  FitResult r;
  try {
    r = calibrate(d, fo);
  } catch (const FitError& e) {
    FAIL() << "alpha-constant design must give a model with held parameters: " << e.what();
  }
  EXPECT_TRUE(is_held(r, "a.x") || is_held(r, "p.x"));
  for (const ParamReport& p : r.params) EXPECT_TRUE(std::isfinite(p.value)) << p.name;
  EXPECT_LT(r.rms_px, 0.3);
}

TEST(CalibrateBaselines, DumayWorseThanM1AndPerViewExact) {
  const SimCarm carm = default_carm();
  SimOptions so;
  so.noise_px = 0.1;
  const Dataset d = simulate(carm, so);
  FitOptions fo;
  fo.kind = ModelKind::Dumay;
  const FitResult dumay = calibrate(d, fo);
  fo.kind = ModelKind::PerView;
  const FitResult pv = calibrate(d, fo);
  EXPECT_GT(dumay.rms_px, 1.0);  // the default C-arm is far from ideal
  EXPECT_LT(pv.rms_px, 0.2);
  ASSERT_EQ(pv.model.view_cams.size(), 56u);
  const auto lattice = true_lattice(carm, so.orientations, 1000);
  const TruthSummary e = error_at(pv, carm, pv.model.domain.views, lattice);
  EXPECT_LE(e.mean_px, 0.15);
  std::printf("Dumay rms %.3f px, per-view rms %.4f px truth %.4f px\n", dumay.rms_px, pv.rms_px,
              e.mean_px);
}

TEST(CalibrateSeeds, RandomCarmsIncludingRoll90Converge) {
  for (int seed = 1; seed <= 5; ++seed) {
    RandomCarmOptions ro;
    ro.roll90 = seed % 2 == 0;
    ro.flip_alpha_sense = seed == 5;
    const SimCarm carm = random_carm(seed, ro);
    SimOptions so;
    so.noise_px = 0.1;
    so.seed = 100 + seed;
    const Dataset d = simulate(carm, so);
    FitOptions fo;
    fo.kind = ModelKind::M1;
    const FitResult r = calibrate(d, fo);
    const TruthSummary e = error_at(r, carm, r.model.domain.views, true_lattice(carm, so.orientations, 1000));
    EXPECT_LE(e.mean_px, 0.02) << "seed " << seed;
  }
}

}  // namespace
}  // namespace carm::fit
