// The truth module (fitter/truth): the metric, checked against exact pixel shifts and
// against the simulator's own chain, and the truth file's reader on the simulator's files
// and on broken ones.
#include "sim/sim.hpp"
#include "truth/truth.hpp"
#include "truth/truth_match.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

namespace carm::fit {
namespace {

Mat34 camera(double f, double u0, double v0, const Mat3& R, const Vec3& t) {
  Mat3 K;
  K << f, 0, u0, 0, f, v0, 0, 0, 1;
  Mat34 Rt;
  Rt << R, t;
  return K * Rt;
}

Mat3 some_rotation() {
  return (Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()) *
          Eigen::AngleAxisd(2.9, Vec3::UnitX()))
      .toRotationMatrix();
}

// World -> camera rotation of a camera at C looking at the world origin, rolled by `roll`.
Mat3 look_at_origin(const Vec3& C, double roll) {
  const Vec3 z = (-C).normalized();
  Vec3 x = z.cross(Vec3(0.3, 1, 0.2)).normalized();
  x = Eigen::AngleAxisd(roll, z) * x;
  Mat3 R;
  R.row(0) = x.transpose();
  R.row(1) = z.cross(x).transpose();
  R.row(2) = z.transpose();
  return R;
}

// ---- truth metric ----------------------------------------------------------------------

TEST(TruthMetric, ImageShiftGivesExactlyItsLength) {
  const Vec3 C(30, -40, -900);  // source position in the world
  const Mat3 R = look_at_origin(C, 0.7);
  const Mat34 P = camera(2500, 512, 500, R, -R * C);
  Mat3 shift = Mat3::Identity();
  shift(0, 2) = 3.0;
  shift(1, 2) = 4.0;
  const std::vector<Vec3> lattice = lattice_around(rays_centre({central_ray(P)}));
  const TruthError e = truth_error_px(P, shift * P, lattice);
  EXPECT_NEAR(e.mean_px, 5.0, 1e-9);
  EXPECT_NEAR(e.max_px, 5.0, 1e-9);
  // Any nonzero scale of either matrix is the same camera.
  EXPECT_NEAR(mean_truth_error_px(-2.5 * P, shift * P * 1e-3, lattice), 5.0, 1e-9);
  EXPECT_NEAR(mean_truth_error_px(P, P, lattice), 0.0, 1e-12);
}

TEST(TruthMetric, FocalChangeErrorGrowsAwayFromTheCentre) {
  const Vec3 C(0, 200, -1000);
  const Mat3 R = look_at_origin(C, -2.0);
  const Mat34 P = camera(2500, 512, 512, R, -R * C);
  const Mat34 Q = camera(2501, 512, 512, R, -R * C);
  const std::vector<Vec3> lattice = lattice_around(rays_centre({central_ray(P)}));
  const TruthError e = truth_error_px(P, Q, lattice);
  EXPECT_GT(e.mean_px, 0.0);
  EXPECT_GT(e.max_px, e.mean_px);
}

TEST(TruthMetric, CentralRayOfAKnownCamera) {
  const Mat3 R = some_rotation();
  const Vec3 C(12, -7, 850);
  const Mat34 P = camera(2000, 500, 520, R, -R * C);
  for (double s : {1.0, -3.0}) {
    const Ray ray = central_ray(s * P);
    EXPECT_NEAR((ray.origin - C).norm(), 0.0, 1e-9);
    EXPECT_NEAR((ray.direction - R.row(2).transpose()).norm(), 0.0, 1e-12);
  }
}

TEST(TruthMetric, RaysCentreIsWhereTheRaysMeet) {
  const Vec3 Q(40, -25, 10);
  std::vector<Ray> rays;
  for (const Vec3& o : {Vec3(0, 0, -800), Vec3(500, 0, -600), Vec3(0, -600, -500)})
    rays.push_back({o, (Q - o).normalized()});
  EXPECT_NEAR((rays_centre(rays) - Q).norm(), 0.0, 1e-4);
  // One ray: the point of its line nearest to the world origin.
  const Vec3 c = rays_centre({{Vec3(100, 0, -800), Vec3::UnitZ()}});
  EXPECT_NEAR((c - Vec3(100, 0, 0)).norm(), 0.0, 1e-3);
}

TEST(TruthMetric, LatticeIs5x5x5Over200mm) {
  const Vec3 c(1, 2, 3);
  const std::vector<Vec3> pts = lattice_around(c);
  ASSERT_EQ(pts.size(), 125u);
  Vec3 lo = pts[0], hi = pts[0], sum = Vec3::Zero();
  for (const Vec3& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    sum += p;
  }
  EXPECT_NEAR((lo - (c - Vec3::Constant(100))).norm(), 0.0, 1e-12);
  EXPECT_NEAR((hi - (c + Vec3::Constant(100))).norm(), 0.0, 1e-12);
  EXPECT_NEAR((sum / 125.0 - c).norm(), 0.0, 1e-12);
}

// An M1 model holding the simulator's true geometry, at its calibrated views.
Model m1_from_sim(const SimCarm& carm, double sid) {
  Model m;
  m.kind = ModelKind::M1;
  m.kin = carm.kin;
  m.focal_kind = FocalKind::Fixed;
  m.f_px = carm.f(sid);
  m.sid_cal_mm = sid;
  for (const Orientation& o : paper_grid()) {
    m.domain.views.push_back({o.alpha_deg, o.beta_deg, sid});
    m.view_pp.emplace_back(carm.u0(o.alpha_deg, o.beta_deg), carm.v0(o.alpha_deg, o.beta_deg));
  }
  return m;
}

TEST(TruthMetric, TrueGeometryThroughReferenceEvalMatchesTheSimulator) {
  // fitter/model's chain and the simulator's (written independently) must agree, and the
  // metric must then be ~0; a 0.5 px principal-point error at one view is 0.5 px there.
  for (bool roll : {false, true}) {
    const SimCarm carm = default_carm(roll);
    Model m = m1_from_sim(carm, 1000.0);
    const auto P_true = [&carm](double a, double b, double s) { return carm.P(a, b, s); };
    std::vector<Ray> rays;
    for (const ViewKey& k : m.domain.views) rays.push_back(central_ray(carm.P(k.alpha_deg, k.beta_deg, k.sid_mm)));
    const std::vector<Vec3> lattice = lattice_around(rays_centre(rays));
    const TruthSummary exact = model_truth_error(m, m.domain.views, P_true, lattice);
    ASSERT_EQ(exact.views.size(), 56u);
    EXPECT_LT(exact.max_px, 1e-6) << "roll " << roll;

    m.view_pp[17].x() += 0.3;
    m.view_pp[17].y() -= 0.4;
    const TruthSummary off = model_truth_error(m, m.domain.views, P_true, lattice);
    EXPECT_NEAR(off.views[17].mean_px, 0.5, 1e-6);
    EXPECT_NEAR(off.worst_view_mean_px, 0.5, 1e-6);
    EXPECT_NEAR(off.mean_px, 0.5 / 56.0, 1e-6);
  }
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "carm_truth_test_" + name;
}

TEST(TruthFile, ReadsTheSimulatorsTruthFile) {
  const SimCarm carm = default_carm();
  SimOptions opt;
  opt.plate_series = true;
  SimTruth truth;
  const Dataset data = simulate(carm, opt, &truth);
  const std::string path = temp_path("truth.json");
  {
    std::ofstream out(path);
    out << truth_to_json(truth);
  }
  const Truth t = read_truth_json(path);
  ASSERT_EQ(t.views.size(), data.views.size());
  int plates = 0;
  for (std::size_t i = 0; i < t.views.size(); ++i) {
    EXPECT_EQ(t.views[i].alpha_deg, data.views[i].alpha_deg);
    EXPECT_EQ(t.views[i].sid_mm, data.views[i].sid_mm);
    EXPECT_EQ(t.views[i].plate_on_detector, data.views[i].setup == Setup::PlateOnDetector);
    plates += t.views[i].plate_on_detector;
    EXPECT_LT((t.views[i].P - truth.views[i].P).cwiseAbs().maxCoeff(),
              1e-12 * truth.views[i].P.cwiseAbs().maxCoeff());
  }
  EXPECT_EQ(plates, 6);

  // The file-based figure equals the one computed from SimCarm::P directly.
  Model m = m1_from_sim(carm, 1000.0);
  m.view_pp[3].x() += 1.0;
  const TruthSummary from_file = model_truth_error(m, t);
  const TruthSummary direct = model_truth_error(
      m, m.domain.views, [&carm](double a, double b, double s) { return carm.P(a, b, s); },
      truth_lattice(t));
  ASSERT_EQ(from_file.views.size(), 56u);
  EXPECT_NEAR(from_file.mean_px, direct.mean_px, 1e-9);
  EXPECT_NEAR(from_file.views[3].mean_px, 1.0, 1e-6);
  std::remove(path.c_str());
}

TEST(TruthFile, BadFilesNameThePathAndTheField) {
  try {
    read_truth_json("/nonexistent/truth.json");
    FAIL() << "no error for a missing file";
  } catch (const TruthFileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/truth.json"), std::string::npos);
  }
  const std::string path = temp_path("bad_truth.json");
  {
    std::ofstream out(path);
    out << R"({"views": [{"alpha_deg": 0, "beta_deg": 0, "sid_mm": 1000, "P": [1, 2, 3]}]})";
  }
  try {
    read_truth_json(path);
    FAIL() << "no error for a short P";
  } catch (const TruthFileError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find(path), std::string::npos) << w;
    EXPECT_NE(w.find("views[0]"), std::string::npos) << w;
    EXPECT_NE(w.find("\"P\""), std::string::npos) << w;
  }
  std::remove(path.c_str());
}

// Strict JSON and the header fields: each refused naming the file and the field.
TEST(TruthFile, StrictJsonFormatAndVersionAreChecked) {
  const std::string view = R"({"alpha_deg": 0, "beta_deg": 0, "sid_mm": 1000, "P": )";
  const std::string P = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1]]}";
  const std::pair<std::string, std::string> cases[] = {
      {R"({"format": "carm-dataset", "views": [)" + view + P + "]}", "format"},
      {R"({"version": 2, "views": [)" + view + P + "]}", "version"},
      {R"({"version": 1.5, "views": [)" + view + P + "]}", "version: 1.5 is not"},
      {R"({"views": [)" + view + "[[NaN, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1]]}]}", "views[0].P"},
      {R"({"views": [)" + view + P + "]} trailing", "top level"},
  };
  const std::string path = temp_path("strict_truth.json");
  for (const auto& [text, field] : cases) {
    std::ofstream(path) << text;
    try {
      read_truth_json(path);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const TruthFileError& e) {
      const std::string w = e.what();
      EXPECT_EQ(w.rfind(path, 0), 0u) << w;
      EXPECT_NE(w.find(field), std::string::npos) << w;
    }
  }
  std::ofstream(path) << R"({"format": "carm-sim-truth", "version": 1, "views": [)" + view + P + "]}";
  EXPECT_EQ(read_truth_json(path).views.size(), 1u);
  std::remove(path.c_str());
}

// A truth file of another C-arm, or of other views, is refused before the fit, naming the
// file and the first view that does not correspond (today: "truth mean 97 px" and no more).
TEST(TruthFile, ATruthOfAnotherCarmOrRunIsRefused) {
  SimOptions opt;
  SimTruth own, other, fewer;
  const Dataset data = simulate(default_carm(), opt, &own);
  simulate(random_carm(5), opt, &other);
  SimOptions less = opt;
  less.orientations.resize(20);
  simulate(default_carm(), less, &fewer);
  auto write = [](const std::string& name, const SimTruth& t) {
    const std::string path = temp_path(name);
    std::ofstream(path) << truth_to_json(t);
    return path;
  };
  const std::string own_path = write("own_truth.json", own);
  EXPECT_NO_THROW(check_truth_matches(data, read_truth_json(own_path), own_path));

  const std::string other_path = write("other_truth.json", other);
  try {
    check_truth_matches(data, read_truth_json(other_path), other_path);
    FAIL() << "another C-arm's truth accepted";
  } catch (const TruthFileError& e) {
    const std::string w = e.what();
    EXPECT_EQ(w.rfind(other_path + ": views[0].P: ", 0), 0u) << w;
    EXPECT_NE(w.find("another C-arm or run"), std::string::npos) << w;
  }
  const std::string fewer_path = write("fewer_truth.json", fewer);
  try {
    check_truth_matches(data, read_truth_json(fewer_path), fewer_path);
    FAIL() << "a truth of other views accepted";
  } catch (const TruthFileError& e) {
    EXPECT_NE(std::string(e.what()).find("20 views, but the dataset"), std::string::npos)
        << e.what();
  }
  Dataset shifted = data;
  shifted.views[4].beta_deg += 1.0;
  try {
    check_truth_matches(shifted, read_truth_json(own_path), own_path);
    FAIL() << "views that do not correspond accepted";
  } catch (const TruthFileError& e) {
    EXPECT_NE(std::string(e.what()).find("views[4]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("do not correspond"), std::string::npos) << e.what();
  }
  for (const std::string& p : {own_path, other_path, fewer_path}) std::remove(p.c_str());
}

}  // namespace
}  // namespace carm::fit
