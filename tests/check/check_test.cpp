// carm-check's computation against the simulator's truth: the board pose it finds, its
// residuals against the C-arm's own model (pass) and against models of a perturbed C-arm
// (the predicted figure, fail), and the 0.5 mm resolution from 3 views.
#include "check.hpp"
#include "sim_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

namespace carm::fit {
namespace {

using test::check_views;
using test::exact_model;
using test::flat_carm;
using test::predicted_check_rms;
using test::write_model;

std::string temp(const std::string& name) { return ::testing::TempDir() + "carm_check_" + name; }

TEST(CheckBoardPose, RecoversTheSimulatorsBoardAndLeavesOnlyTheNoise) {
  const SimCarm carm = flat_carm();
  const ModelFile model(write_model(exact_model(carm), temp("exact.carm")));
  const Dataset data = check_views(carm, 0.1, 11);
  const CheckResult r = run_check(model, data, CheckThresholds{});
  ASSERT_EQ(r.views.size(), 3u);
  // The simulator's board frame is the world frame: the pose is the identity.
  EXPECT_LT(Eigen::AngleAxisd(r.board.pose.R).angle() * 180 / M_PI, 0.01);
  EXPECT_LT(r.board.pose.t.norm(), 0.1);
  EXPECT_TRUE(r.board.converged);
  // Isotropic noise of sigma 0.1 px per axis: rms of the 2-D residual sigma sqrt(2), less
  // the 6 of ~4000 degrees of freedom the pose takes.
  EXPECT_NEAR(r.rms_px, 0.1 * std::sqrt(2.0), 0.01);
  EXPECT_EQ(r.verdict, Verdict::Pass);
  // mm at the isocentre: px * d / f; the default C-arm's source is ~760 mm from it, f =
  // (1000 + 4.5) / 0.4 px.
  for (const ViewCheck& v : r.views) EXPECT_NEAR(v.mm_per_px, 760.0 / (1004.5 / 0.4), 0.01);
}

TEST(CheckBoardPose, NoiseFreeViewsOfTheOwnModelGiveZero) {
  const SimCarm carm = flat_carm();
  const ModelFile model(write_model(exact_model(carm), temp("exact0.carm")));
  const CheckResult r = run_check(model, check_views(carm, 0.0, 1), CheckThresholds{});
  EXPECT_LT(r.max_px, 1e-6);
}

// A model of a perturbed C-arm: the check's figure is the perturbation's predicted effect.
struct Perturbation {
  const char* name;
  void (*apply)(Model*);
};
const Perturbation kPerturbations[] = {
    {"alpha axis 0.5 mm sideways", [](Model* m) { m->kin.p.x() += 0.5; }},
    {"source circle radius +0.5 mm", [](Model* m) { m->kin.r += 0.5; }},
    {"alpha axis 4 mm sideways", [](Model* m) { m->kin.p.x() += 4.0; }},
    {"detector roll 0.2 deg", [](Model* m) {
       m->kin.Eac = m->kin.Eac * Eigen::AngleAxisd(0.2 * M_PI / 180, Vec3::UnitZ()).toRotationMatrix();
     }},
};

TEST(CheckPerturbed, ReportsThePredictedReprojectionEffect) {
  const SimCarm carm = flat_carm();
  const Dataset data = check_views(carm, 0.0, 1);
  for (const Perturbation& p : kPerturbations) {
    Model m = exact_model(carm);
    p.apply(&m);
    const ModelFile model(write_model(m, temp("perturbed.carm")));
    const CheckResult r = run_check(model, data, CheckThresholds{});
    const double predicted = predicted_check_rms(m, carm, data);
    EXPECT_GT(predicted, 0.02) << p.name;  // the perturbation is visible at all
    EXPECT_NEAR(r.rms_px, predicted, 0.03 * predicted + 1e-4) << p.name;
  }
}

TEST(CheckPerturbed, FailsAndWarnsAgainstTheLimits) {
  const SimCarm carm = flat_carm();
  const Dataset data = check_views(carm, 0.1, 3);
  Model m = exact_model(carm);
  m.kin.p.x() += 4.0;  // alpha axis 4 mm off
  const ModelFile model(write_model(m, temp("far.carm")));
  const double predicted = predicted_check_rms(m, carm, check_views(carm, 0.0, 3));
  CheckThresholds limits;
  limits.warn_px = 0.5 * predicted;
  limits.fail_px = 0.8 * predicted;
  EXPECT_EQ(run_check(model, data, limits).verdict, Verdict::Fail);
  limits.fail_px = 2.0 * predicted;
  EXPECT_EQ(run_check(model, data, limits).verdict, Verdict::Warn);
  limits.warn_px = 1.9 * predicted;
  EXPECT_EQ(run_check(model, data, limits).verdict, Verdict::Pass);
  // The mm limits judge the same figure in mm at the isocentre.
  const CheckResult r = run_check(model, data, CheckThresholds{});
  limits.warn_mm = 0.5 * r.worst_view_rms_mm;
  limits.fail_mm = 0.9 * r.worst_view_rms_mm;
  EXPECT_EQ(run_check(model, data, limits).verdict, Verdict::Fail);
}

// From 3 views with 0.1 px noise, a 0.5 mm shift of the model's isocentre (the alpha axis
// moved sideways) moves the check's rms by the predicted amount, far above its spread
// over noise draws.
TEST(CheckResolution, HalfAMillimetreAtTheIsocentreFromThreeViews) {
  const SimCarm carm = flat_carm();
  Model shifted = exact_model(carm);
  shifted.kin.p.x() += 0.5;
  const ModelFile exact(write_model(exact_model(carm), temp("res_exact.carm")));
  const ModelFile off(write_model(shifted, temp("res_off.carm")));
  const double effect = predicted_check_rms(shifted, carm, check_views(carm, 0.0, 1));
  const int n = 20;
  double s0 = 0, s0sq = 0, s1 = 0;
  for (int seed = 1; seed <= n; ++seed) {
    const Dataset data = check_views(carm, 0.1, seed);
    const double r0 = run_check(exact, data, CheckThresholds{}).rms_px;
    const double r1 = run_check(off, data, CheckThresholds{}).rms_px;
    s0 += r0;
    s0sq += r0 * r0;
    s1 += r1;
  }
  const double mean0 = s0 / n, sd0 = std::sqrt(std::max(0.0, s0sq / n - mean0 * mean0));
  const double mean1 = s1 / n;
  // Noise and model error add in quadrature (they are independent).
  const double expected = std::sqrt(mean0 * mean0 + effect * effect);
  EXPECT_NEAR(mean1, expected, 0.05 * (expected - mean0));
  EXPECT_GT(mean1 - mean0, 10 * sd0) << "shift " << mean1 - mean0 << " px, noise sd " << sd0;
}

TEST(CheckInput, RefusesViewsTheModelCannotAnswerAndEmptyInput) {
  const SimCarm carm = flat_carm();
  Model m = exact_model(carm);
  m.kind = ModelKind::M2;  // fixed focal at 1150 mm: views at 1000 mm cannot be answered
  m.focal_kind = FocalKind::Fixed;
  m.f_px = carm.f(1150);
  m.sid_cal_mm = 1150;
  m.domain.sid_min_mm = m.domain.sid_max_mm = 1150;
  test::set_domain_views(&m, 1150);
  const ModelFile model(write_model(m, temp("m2.carm")));
  try {
    run_check(model, check_views(carm, 0.1, 1), CheckThresholds{});
    FAIL() << "no error";
  } catch (const CheckInputError& e) {
    EXPECT_NE(std::string(e.what()).find("view 0 (alpha -30"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sid_not_calibrated"), std::string::npos) << e.what();
  }
  const ModelFile exact(write_model(exact_model(carm), temp("e.carm")));
  Dataset few = check_views(carm, 0.1, 1);
  for (DatasetView& v : few.views) v.points.resize(3);
  EXPECT_THROW(run_check(exact, few, CheckThresholds{}), CheckInputError);
}

TEST(CheckThresholds, RefuseNonsenseByOptionName) {
  CheckThresholds t;
  t.warn_px = 3;
  try {
    t.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--warn-px"), std::string::npos);
  }
  t = CheckThresholds{};
  t.fail_mm = -1;
  EXPECT_THROW(t.validate(), std::invalid_argument);
}

TEST(ModelFileTest, UnloadableFilesAreModelLoadErrors) {
  EXPECT_THROW(ModelFile("/nonexistent/m.carm"), ModelLoadError);
  const std::string path = temp("garbage.carm");
  std::ofstream(path) << std::string(64, 'x');  // long enough to reach the magic check
  try {
    ModelFile f(path);
    FAIL();
  } catch (const ModelLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("bad_magic"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace carm::fit
