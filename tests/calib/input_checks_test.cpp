// calibrate() on simulated data with one defect injected: each is refused (or, for one bad
// view, skipped) with a message that names the cause and the view, instead of the fit
// converging to nonsense or failing with a misleading hint. Also the quality gate and the
// blob's limits. Thresholds and margins: docs/model.md, "Input checks" and "Quality gate".
#include "calib/calibrate.hpp"
#include "sim/sim.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>

namespace carm::fit {
namespace {

constexpr double kRadPerDeg = 3.14159265358979323846 / 180.0;

Dataset good(std::uint64_t seed = 1) {
  SimOptions so;
  so.seed = seed;
  return simulate(default_carm(), so);
}

FitOptions m1() {
  FitOptions fo;
  fo.kind = ModelKind::M1;
  return fo;
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// calibrate() must throw exactly a FitError (not the quality gate); returns the message.
std::string fit_error(const Dataset& d, const FitOptions& fo = m1()) {
  try {
    calibrate(d, fo);
  } catch (const QualityGateError& e) {
    ADD_FAILURE() << "the quality gate answered, not the input check: " << e.what();
    return e.what();
  } catch (const FitError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return "";
}

std::string notes_of(const FitResult& r) {
  std::string s;
  for (const std::string& n : r.notes) s += n + "\n";
  return s;
}

TEST(InputChecks, AnglesInRadiansAreNamed) {
  Dataset d = good();
  for (DatasetView& v : d.views) {
    v.alpha_deg *= kRadPerDeg;
    v.beta_deg *= kRadPerDeg;
  }
  const std::string w = fit_error(d);
  std::cout << w << "\n";  // the figures docs/model.md quotes
  EXPECT_TRUE(has(w, "look like radians; give degrees")) << w;
  EXPECT_TRUE(has(w, "views[")) << w;
  EXPECT_FALSE(has(w, "sign and units of the beta")) << w;
}

TEST(InputChecks, SwappedAxesAreNamed) {
  Dataset d = good();
  for (DatasetView& v : d.views) std::swap(v.alpha_deg, v.beta_deg);
  const std::string w = fit_error(d);
  EXPECT_TRUE(has(w, "look swapped")) << w;
  EXPECT_TRUE(has(w, "views[")) << w;
}

TEST(InputChecks, AnglesNotRecordedAreNamed) {
  Dataset d = good();
  for (DatasetView& v : d.views) v.alpha_deg = v.beta_deg = 0;
  const std::string w = fit_error(d);
  EXPECT_TRUE(has(w, "the angles were not recorded")) << w;
  EXPECT_TRUE(has(w, "views[0] (alpha 0.00 deg")) << w;
}

// A narrow sweep (alpha -12..12, beta -12..12 deg) given in radians spans 0.42: too little
// for the file-side radians check, so it is judged here, from the images, and the message
// must name radians as a likely cause, not only "not recorded".
TEST(InputChecks, NarrowSweepInRadiansIsNamed) {
  SimOptions so;
  so.orientations.clear();
  for (double a : {-12.0, -6.0, 0.0, 6.0, 12.0})
    for (double b : {-12.0, 0.0, 12.0}) so.orientations.push_back({a, b});
  Dataset d = simulate(default_carm(), so);
  for (DatasetView& v : d.views) {
    v.alpha_deg *= kRadPerDeg;
    v.beta_deg *= kRadPerDeg;
  }
  const std::string w = fit_error(d);
  EXPECT_TRUE(has(w, "look like radians")) << w;
  // All at (0, 0): not radians, and the message does not say so.
  for (DatasetView& v : d.views) v.alpha_deg = v.beta_deg = 0;
  EXPECT_FALSE(has(fit_error(d), "radians"));
}

TEST(InputChecks, OneSidInCmIsNamedNotSilentlyM3) {
  Dataset d = good();
  d.views[5].sid_mm = 100.0;  // 1000 mm in cm
  const std::string w = fit_error(d, FitOptions{});  // today: m3 chosen, fitted, exit 0
  EXPECT_TRUE(has(w, "views[5] (")) << w;
  EXPECT_TRUE(has(w, "SID looks like cm")) << w;
}

TEST(InputChecks, OneSidOffBy25PercentIsNamed) {
  Dataset d = good();
  d.views[7].sid_mm = 1250.0;
  const std::string w = fit_error(d, FitOptions{});
  EXPECT_TRUE(has(w, "views[7] (")) << w;
  EXPECT_TRUE(has(w, "SID inconsistent with the focal length")) << w;
}

TEST(InputChecks, EverySidWrongAgainstThePitchIsNamed) {
  Dataset d = good();
  for (DatasetView& v : d.views) v.sid_mm = 1250.0;  // the images say 1004.5 mm
  const std::string w = fit_error(d);
  EXPECT_TRUE(has(w, "SID inconsistent")) << w;
  EXPECT_TRUE(has(w, "pixel_spacing_mm")) << w;
}

TEST(InputChecks, PhantomInWrongUnitsIsNamed) {
  for (double scale : {1e-3, 0.1}) {
    Dataset d = good();
    for (auto& [id, X] : d.phantom) X *= scale;
    const std::string w = fit_error(d);
    EXPECT_TRUE(has(w, "phantom is likely in the wrong units")) << w;
    EXPECT_TRUE(has(w, scale < 0.01 ? "metres?" : "cm?")) << w;
    EXPECT_TRUE(has(w, "views[0] (")) << w;
  }
}

TEST(InputChecks, DegeneratePhantomIsRefusedAsSuch) {
  Dataset line = good();
  for (auto& [id, X] : line.phantom) X = Vec3(X.x(), 0, 0);
  std::string w = fit_error(line);
  EXPECT_TRUE(has(w, "phantom points lie on one line")) << w;
  Dataset point = good();
  for (auto& [id, X] : point.phantom) X = Vec3(1, 2, 3);
  w = fit_error(point);
  EXPECT_TRUE(has(w, "phantom points coincide")) << w;
  Dataset huge = good();
  huge.phantom.begin()->second.x() = 1e300;
  w = fit_error(huge);
  EXPECT_TRUE(has(w, "phantom point 0 is at (1e+300")) << w;
  for (const std::string& m : {fit_error(line), w})
    EXPECT_FALSE(has(m, "sign and units of the beta")) << m;
}

TEST(InputChecks, OneCollinearViewIsSkippedAndNamed) {
  Dataset d = good();
  d.views[3].image = "view_003.png";
  for (std::size_t i = 0; i < d.views[3].points.size(); ++i) {
    d.views[3].points[i].u = 100 + 0.5 * double(i);
    d.views[3].points[i].v = 200 + 0.25 * double(i);
  }
  const FitResult r = calibrate(d, m1());
  EXPECT_EQ(r.views.size(), d.views.size() - 1);
  for (const ViewReport& v : r.views) EXPECT_NE(v.dataset_index, 3);
  const std::string n = notes_of(r);
  EXPECT_TRUE(has(n, "views[3] (alpha -30.00 deg, beta -10.00 deg, SID 1000.0 mm, image "
                     "view_003.png) skipped as degenerate")) << n;
  EXPECT_TRUE(has(n, "lie on one line")) << n;
  EXPECT_LT(r.rms_px, 0.3);
}

TEST(InputChecks, AViewOnOnePixelIsSkippedAndNamed) {
  Dataset d = good();
  for (ImagePoint& p : d.views[10].points) p.u = 400, p.v = 300;
  const FitResult r = calibrate(d, m1());
  EXPECT_EQ(r.views.size(), d.views.size() - 1);
  const std::string n = notes_of(r);
  EXPECT_TRUE(has(n, "views[10] (")) << n;
  EXPECT_TRUE(has(n, "one pixel")) << n;
}

TEST(InputChecks, TooManyDegenerateViewsAreNamedInTheRefusal) {
  Dataset d = good();
  d.views.resize(4);
  for (int j = 0; j < 2; ++j)
    for (ImagePoint& p : d.views[j].points) p.u = 400, p.v = 300;
  const std::string w = fit_error(d);
  EXPECT_TRUE(has(w, "skipped as degenerate: views[0] (")) << w;
  EXPECT_TRUE(has(w, "views[1] (")) << w;
}

// Angle read-outs off by up to 2 deg per view: within the input check's tolerance (the
// rotations still roughly match), but no rigid C-arm with smooth u0, v0 (M2) explains the
// images. (M1's per-view principal points absorb most of it.)
Dataset jittered() {
  Dataset d = good();
  SimRng rng(99);
  for (DatasetView& v : d.views) {
    v.alpha_deg += rng.uniform(-2.0, 2.0);
    v.beta_deg += rng.uniform(-2.0, 2.0);
  }
  return d;
}

FitOptions m2() {
  FitOptions fo;
  fo.kind = ModelKind::M2;
  return fo;
}

TEST(QualityGate, RefusesAFitFarAboveItsPerViewBaseline) {
  try {
    calibrate(jittered(), m2());
    FAIL() << "the gate let the fit through";
  } catch (const QualityGateError& e) {
    const std::string w = e.what();
    EXPECT_TRUE(has(w, "per-view cameras")) << w;
    EXPECT_TRUE(has(w, "likeliest causes, in order: angles in radians")) << w;
    EXPECT_TRUE(has(w, "--dewarp")) << w;
    EXPECT_LT(w.find("radians"), w.find("swapped")) << w;
    EXPECT_LT(w.find("swapped"), w.find("phantom")) << w;
    EXPECT_LT(w.find("phantom"), w.find("distortion")) << w;
  }
}

// A phantom file that is not the board imaged: even per-view cameras cannot explain it.
TEST(QualityGate, RefusesAPhantomThatNoCameraExplains) {
  Dataset d = good();
  SimRng rng(3);
  for (auto& [id, X] : d.phantom) X += Vec3(rng.uniform(-2, 2), rng.uniform(-2, 2), 0);
  try {
    calibrate(d, m1());
    FAIL() << "the gate let the fit through";
  } catch (const QualityGateError& e) {
    const std::string w = e.what();
    EXPECT_TRUE(has(w, "even per-view cameras")) << w;
    EXPECT_TRUE(has(w, "likeliest causes, in order: a phantom file that is not the one")) << w;
  }
}

TEST(QualityGate, AcceptPoorFitReturnsTheFitMarked) {
  FitOptions fo = m2();
  fo.accept_poor_fit = true;
  const FitResult r = calibrate(jittered(), fo);
  EXPECT_FALSE(r.gate_passed);
  EXPECT_TRUE(has(r.gate_reason, "excess")) << r.gate_reason;
  EXPECT_GT(r.rms_px, 4 * r.per_view_rms_px);
  EXPECT_TRUE(has(notes_of(r), "--accept-poor-fit accepted it"));
  for (const std::string& n : r.notes)  // the figures docs/model.md quotes
    if (has(n, "physics checks") || has(n, "quality gate")) std::cout << n << "\n";
}

TEST(QualityGate, GoodDataPassesWithItsFigures) {
  const FitResult r = calibrate(good(), m1());
  EXPECT_TRUE(r.gate_passed);
  EXPECT_GT(r.per_view_rms_px, 0.1);
  EXPECT_LT(r.per_view_rms_px, 0.2);
  EXPECT_TRUE(has(notes_of(r), "quality gate passed"));
  EXPECT_TRUE(has(notes_of(r), "physics checks: angles"));
}

TEST(BlobLimits, M1AboveTheRuntimesViewTableIsRefusedBeforeTheFit) {
  SimOptions so;
  so.orientations.clear();
  for (int a = -30; a <= 30; a += 5)
    for (int b = -40; b <= 32; b += 8) so.orientations.push_back({double(a), double(b)});
  ASSERT_GT(so.orientations.size(), 128u);
  const Dataset d = simulate(default_carm(), so);
  const std::string w = fit_error(d);
  EXPECT_TRUE(has(w, "CARM_MAX_M1_VIEWS")) << w;
  EXPECT_TRUE(has(w, "--model m2")) << w;
  FitOptions pv;
  pv.kind = ModelKind::PerView;
  EXPECT_TRUE(has(fit_error(d, pv), "CARM_MAX_PER_VIEW_VIEWS"));
}

TEST(BlobLimits, DegreesAboveTheBlobsLimitAreRefused) {
  FitOptions fo;
  fo.deg_u = 7;
  EXPECT_THROW(fo.validate(), std::invalid_argument);
  fo.deg_u = 6;
  fo.max_degree = 7;
  EXPECT_THROW(fo.validate(), std::invalid_argument);
  fo.max_degree = 6;
  EXPECT_NO_THROW(fo.validate());
}

}  // namespace
}  // namespace carm::fit
