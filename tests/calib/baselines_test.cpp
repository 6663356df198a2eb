// calibrate() with baselines: the Dumay and per-view baselines, started from the main fit's
// initialisation and M1 stage (and the per-view cameras of an M1 main fit), must give the
// figures and models of separate calibrate() calls of their kinds, bit for bit, on any
// thread count; and the per-view baseline must still match the simulator's geometry.
#include "calib/calibrate.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"

#include <gtest/gtest.h>

#include <cstring>

namespace carm::fit {
namespace {

// Bitwise equality of two doubles (NaN-safe, -0 differs from 0).
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same_fit(const FitResult& a, const FitResult& b, const char* what) {
  EXPECT_TRUE(same_bits(a.rms_px, b.rms_px)) << what << " rms " << a.rms_px << " vs " << b.rms_px;
  EXPECT_TRUE(same_bits(a.mean_px, b.mean_px)) << what;
  EXPECT_TRUE(same_bits(a.max_px, b.max_px)) << what;
  EXPECT_EQ(a.n_points, b.n_points) << what;
  EXPECT_EQ(a.n_params, b.n_params) << what;
  EXPECT_EQ(a.rejected.size(), b.rejected.size()) << what;
  ASSERT_EQ(a.model.view_cams.size(), b.model.view_cams.size()) << what;
  for (std::size_t j = 0; j < a.model.view_cams.size(); ++j) {
    const auto& ca = a.model.view_cams[j];
    const auto& cb = b.model.view_cams[j];
    EXPECT_EQ(std::memcmp(&ca, &cb, sizeof ca), 0) << what << " view camera " << j;
  }
  EXPECT_TRUE(same_bits(a.model.kin.r, b.model.kin.r)) << what;
  EXPECT_TRUE(same_bits(a.model.f_px, b.model.f_px)) << what;
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(same_bits(a.model.kin.a[i], b.model.kin.a[i])) << what;
}

void check_baselines_match(const Dataset& d, FitOptions main_opt, int jobs) {
  main_opt.jobs = jobs;
  std::vector<BaselineFit> b;
  const FitResult main_fit =
      calibrate(d, main_opt, {ModelKind::Dumay, ModelKind::PerView}, &b);
  const FitResult alone = calibrate(d, main_opt);
  expect_same_fit(main_fit, alone, "main fit");
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].kind, ModelKind::Dumay);
  EXPECT_EQ(b[1].kind, ModelKind::PerView);
  for (std::size_t k = 0; k < b.size(); ++k) {
    ASSERT_TRUE(b[k].ran) << b[k].error;
    FitOptions o = main_opt;
    o.kind = b[k].kind;
    o.deg_u = o.deg_v = -1;
    o.accept_poor_fit = true;
    o.jobs = 1;
    const FitResult separate = calibrate(d, o);
    expect_same_fit(b[k].result, separate, k == 0 ? "dumay" : "per-view");
    EXPECT_EQ(b[k].result.model.kind, b[k].kind);
    EXPECT_GT(b[k].result.seconds, 0.0);
  }
}

// The simulator's default C-arm on the paper's 56 views, 0.1 px noise.
SimOptions paper_grid() {
  SimOptions so;
  so.noise_px = 0.1;
  return so;
}

FitOptions fit_kind(ModelKind kind) {
  FitOptions fo;
  fo.kind = kind;
  return fo;
}

TEST(CalibrateWithBaselines, SameAsSeparateCallsAfterM1OnAnyThreadCount) {
  const Dataset d = simulate(default_carm(), paper_grid());
  check_baselines_match(d, fit_kind(ModelKind::M1), 1);
  check_baselines_match(d, fit_kind(ModelKind::M1), 2);
}

TEST(CalibrateWithBaselines, SameAsSeparateCallsAfterM2) {
  // The main fit's per-view cameras are M2's here, not M1's: the per-view baseline solves
  // its own from the shared M1 stage.
  const Dataset d = simulate(default_carm(), paper_grid());
  FitOptions fo = fit_kind(ModelKind::M2);
  fo.deg_u = fo.deg_v = 1;
  check_baselines_match(d, fo, 2);
}

TEST(CalibrateWithBaselines, PerViewBaselineAgainstTruth) {
  const SimCarm carm = default_carm();
  const SimOptions so = paper_grid();
  const Dataset d = simulate(carm, so);
  std::vector<BaselineFit> b;
  calibrate(d, fit_kind(ModelKind::M1), {ModelKind::PerView}, &b);
  ASSERT_EQ(b.size(), 1u);
  ASSERT_TRUE(b[0].ran) << b[0].error;
  const Model& m = b[0].result.model;
  ASSERT_EQ(m.view_cams.size(), 56u);
  std::vector<Ray> rays;
  for (const Orientation& o : so.orientations)
    rays.push_back(central_ray(carm.P(o.alpha_deg, o.beta_deg, 1000)));
  const TruthSummary e = model_truth_error(
      m, m.domain.views, [&](double a, double bb, double s) { return carm.P(a, bb, s); },
      lattice_around(rays_centre(rays), 100.0, 5));
  EXPECT_LE(e.mean_px, 0.15);  // as CalibrateBaselines.DumayWorseThanM1AndPerViewExact
}

TEST(CalibrateWithBaselines, RefusesAKindThatIsNoBaseline) {
  const Dataset d = simulate(default_carm(), paper_grid());
  std::vector<BaselineFit> b;
  EXPECT_THROW(calibrate(d, FitOptions{}, {ModelKind::M2}, &b), std::invalid_argument);
  EXPECT_THROW(calibrate(d, FitOptions{}, {ModelKind::Dumay}, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace carm::fit
