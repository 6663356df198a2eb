// The simulator against truth it did not produce: the fitter's reference_eval (a separate
// implementation of the chain), geometric invariants of the C-arm, the statistics of the
// perturbations it was asked for, and the plate relation (31) of the paper.
#include "sim/sim.hpp"

#include <cjson/cJSON.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>

#include "dataset/dataset.hpp"
#include "model/model.hpp"
#include "plate_similarity.hpp"

namespace carm::fit {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Vector2d exact(const Mat34& P, const Vec3& X) {
  Eigen::Vector2d uv;
  EXPECT_TRUE(project(P, X, &uv));
  return uv;
}

// An M3 model whose u0/v0 "polynomials" are the constant truth of one view: reference_eval
// must then give exactly the simulator's P at that view.
Model model_at(const SimCarm& c, double alpha, double beta) {
  Model m;
  m.kind = ModelKind::M3;
  m.kin = c.kin;
  m.focal_kind = FocalKind::LinearSid;
  m.k_px_per_mm = c.k_px_per_mm();
  m.delta_mm = c.delta_mm;
  m.pixel_pitch_mm = c.pixel_pitch_mm;
  m.u0_poly.degree = m.v0_poly.degree = 0;
  m.u0_poly.coef = {c.u0(alpha, beta)};
  m.v0_poly.coef = {c.v0(alpha, beta)};
  m.domain.alpha_min_deg = -90;
  m.domain.alpha_max_deg = 90;
  m.domain.beta_min_deg = -90;
  m.domain.beta_max_deg = 90;
  m.domain.sid_min_mm = 500;
  m.domain.sid_max_mm = 2000;
  return m;
}

TEST(SimRng, PortableStreams) {
  // std::mt19937_64 is fully specified by the standard: its 10000th output from the default
  // seed is fixed by [rand.predef]. SimRng builds on it with hand-written maps only.
  std::mt19937_64 ref;
  for (int i = 0; i < 9999; ++i) ref();
  EXPECT_EQ(ref(), 9981545732273789042ull);

  std::mt19937_64 g(77);
  SimRng rng(77);
  for (int i = 0; i < 1000; ++i) {
    const double u = rng.uniform();
    EXPECT_EQ(u, static_cast<double>(g() >> 11) / 9007199254740992.0);
    ASSERT_TRUE(u >= 0.0 && u < 1.0);
  }
  // Box-Muller: sample moments of 200000 normals.
  double s1 = 0, s2 = 0, s4 = 0, s01 = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    double a, b;
    rng.normal_pair(&a, &b);
    s1 += a + b;
    s2 += a * a + b * b;
    s4 += a * a * a * a + b * b * b * b;
    s01 += a * b;
  }
  EXPECT_NEAR(s1 / (2 * n), 0.0, 0.01);
  EXPECT_NEAR(s2 / (2 * n), 1.0, 0.01);
  EXPECT_NEAR(s4 / (2 * n), 3.0, 0.05);  // the kurtosis of a normal
  EXPECT_NEAR(s01 / n, 0.0, 0.01);
}

TEST(SimGrid, PaperGridsAndBoard) {
  const auto g = paper_grid();
  ASSERT_EQ(g.size(), 56u);
  int zero_alpha = 0;
  for (const auto& o : g) zero_alpha += o.alpha_deg == 0.0;
  EXPECT_EQ(zero_alpha, 8);
  EXPECT_EQ(g.front().alpha_deg, -30.0);
  EXPECT_EQ(g.front().beta_deg, -45.0);
  EXPECT_EQ(paper_holdout_grid().size(), 20u);
  const auto b = paper_board();
  ASSERT_EQ(b.size(), 729u);
  EXPECT_EQ(b.at(0), Vec3(-130, -130, 0));
  EXPECT_EQ(b.at(1), Vec3(-120, -130, 0));  // row-major: id + 1 is the next column
  EXPECT_EQ(b.at(27), Vec3(-130, -120, 0));
  EXPECT_EQ(b.at(364), Vec3(0, 0, 0));  // the centre
  EXPECT_EQ(b.at(728), Vec3(130, 130, 0));
}

TEST(SimCarmTruth, MatchesReferenceEval) {
  std::vector<SimCarm> carms = {default_carm(), default_carm(true), random_carm(3),
                                random_carm(4, {true, true})};
  std::vector<Orientation> orients = paper_grid();
  for (const auto& o : paper_holdout_grid()) orients.push_back(o);
  orients.push_back({-87.0, 61.0});  // far outside: the chain must still agree
  int n = 0;
  for (const SimCarm& c : carms)
    for (const Orientation& o : orients)
      for (double sid : {900.0, 1037.5, 1200.0}) {
        Pose pose;
        ASSERT_EQ(reference_eval(model_at(c, o.alpha_deg, o.beta_deg), o.alpha_deg, o.beta_deg, sid,
                                 &pose),
                  EvalStatus::Ok);
        const Mat34 P = c.P(o.alpha_deg, o.beta_deg, sid);
        EXPECT_LT((P - pose.P).norm(), 1e-10 * P.norm())
            << c.name << " alpha " << o.alpha_deg << " beta " << o.beta_deg << " sid " << sid;
        ++n;
      }
  EXPECT_EQ(n, 4 * 77 * 3);
}

TEST(SimCarmTruth, GeometricInvariants) {
  for (const SimCarm& c : {default_carm(), random_carm(21), random_carm(22, {true, false})}) {
    const Kinematics& k = c.kin;
    auto to_w = [&](const Vec3& x_ref) { return Vec3(k.E0_R * x_ref + k.E0_t); };
    // beta swings the source on a circle of radius r about O = (0, 0, r) of ref.
    const Vec3 O = to_w(Vec3(0, 0, k.r));
    for (double b : {-45.0, -10.0, 0.0, 25.0, 30.0}) {
      const Vec3 S = c.T_w_cam(0.0, b).topRightCorner<3, 1>();
      EXPECT_NEAR((S - O).norm(), k.r, 1e-9);
    }
    // alpha keeps the source at a constant distance from the alpha axis, and moves it by
    // the chord 2 rho sin(alpha / 2).
    const Vec3 p = to_w(k.p), a = k.E0_R * k.a;
    const Vec3 S0 = to_w(Vec3::Zero());
    auto axis_dist = [&](const Vec3& x) { return ((x - p) - a * a.dot(x - p)).norm(); };
    const double rho = axis_dist(S0);
    for (double al : {-30.0, -5.0, 20.0}) {
      const Vec3 S = c.T_w_cam(al, 0.0).topRightCorner<3, 1>();
      EXPECT_NEAR(axis_dist(S), rho, 1e-9);
      EXPECT_NEAR((S - S0).norm(), 2 * rho * std::sin(std::fabs(al) * kDeg / 2), 1e-9);
    }
    // The stated non-idealities are present: the alpha axis is tilted from y by 0.5-2 deg,
    // the board sits 20-60 mm from the isocentre, the detector is tilted.
    const double tilt = std::acos(std::fabs(k.a.y())) / kDeg;
    EXPECT_GE(tilt, 0.5);
    EXPECT_LE(tilt, 2.0);
    const Vec3 board_in_ref = k.E0_R.transpose() * (-k.E0_t);
    const double off = (board_in_ref - Vec3(0, 0, k.r)).norm();
    EXPECT_GE(off, 20.0);
    EXPECT_LE(off, 60.0);
    const double ac_tilt = std::acos(k.Eac(2, 2)) / kDeg;  // camera z against mot z
    EXPECT_GE(ac_tilt, 0.2);
    EXPECT_LE(ac_tilt, 1.0 + 1e-9);
    // The principal point wanders by a few px over the paper's grid, not more.
    double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
    for (const auto& o : paper_grid()) {
      umin = std::min(umin, c.u0(o.alpha_deg, o.beta_deg));
      umax = std::max(umax, c.u0(o.alpha_deg, o.beta_deg));
      vmin = std::min(vmin, c.v0(o.alpha_deg, o.beta_deg));
      vmax = std::max(vmax, c.v0(o.alpha_deg, o.beta_deg));
    }
    EXPECT_GT(umax - umin, 2.0);
    EXPECT_LT(umax - umin, 20.0);
    EXPECT_GT(vmax - vmin, 2.0);
    EXPECT_LT(vmax - vmin, 20.0);
  }
}

TEST(SimCarmTruth, RandomCarmsAreUsable) {
  // Every random C-arm must give the fitter enough points in every paper view.
  SimOptions opt;
  opt.noise_px = 0;
  opt.sids = {900, 1200};
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    const SimCarm c = random_carm(seed, {seed % 2 == 0, seed % 3 == 0});
    SimTruth t;
    const Dataset d = simulate(c, opt, &t);
    EXPECT_EQ(d.views.size(), 112u) << "seed " << seed;
    EXPECT_TRUE(t.omitted.empty());
    std::size_t fewest = 1000;
    for (const auto& v : d.views) fewest = std::min(fewest, v.points.size());
    EXPECT_GE(fewest, 350u) << "seed " << seed;
  }
}

TEST(Simulate, Reproducible) {
  SimOptions opt;
  opt.noise_px = 0.2;
  opt.drop_fraction = 0.1;
  opt.outlier_fraction = 0.02;
  opt.sids = {950};
  opt.plate_series = true;
  opt.seed = 99;
  SimTruth t1, t2, t3;
  const std::string a = dataset_to_json(simulate(random_carm(5), opt, &t1), "a");
  const std::string b = dataset_to_json(simulate(random_carm(5), opt, &t2), "b");
  EXPECT_EQ(a, b);
  EXPECT_EQ(truth_to_json(t1), truth_to_json(t2));
  opt.seed = 100;
  EXPECT_NE(a, dataset_to_json(simulate(random_carm(5), opt, &t3), "c"));
  EXPECT_NE(truth_to_json(t1), truth_to_json(t3));  // the options' seed differs
  // A different C-arm seed gives a different C-arm.
  EXPECT_NE(random_carm(5).kin.r, random_carm(6).kin.r);
}

TEST(Simulate, NoiseStatistics) {
  const SimCarm c = default_carm();
  SimOptions opt;
  opt.noise_px = 0.5;
  opt.sids = {1000, 1150};
  SimTruth t;
  const Dataset d = simulate(c, opt, &t);
  double s1u = 0, s1v = 0, s2u = 0, s2v = 0, suv = 0;
  std::size_t n = 0;
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    for (const ImagePoint& p : d.views[j].points) {
      const Eigen::Vector2d e = exact(t.views[j].P, d.phantom.at(p.id));
      const double du = p.u - e.x(), dv = p.v - e.y();
      s1u += du, s1v += dv, s2u += du * du, s2v += dv * dv, suv += du * dv;
      ++n;
    }
  }
  ASSERT_GT(n, 50000u);
  const double su = std::sqrt(s2u / n), sv = std::sqrt(s2v / n);
  EXPECT_NEAR(su / opt.noise_px, 1.0, 0.03);
  EXPECT_NEAR(sv / opt.noise_px, 1.0, 0.03);
  EXPECT_LT(std::fabs(s1u / n), 5 * opt.noise_px / std::sqrt(double(n)));
  EXPECT_LT(std::fabs(s1v / n), 5 * opt.noise_px / std::sqrt(double(n)));
  EXPECT_LT(std::fabs(suv / n) / (su * sv), 0.02);

  // Without noise the points are the exact projections.
  opt.noise_px = 0;
  const Dataset z = simulate(c, opt, &t);
  double worst = 0;
  for (std::size_t j = 0; j < z.views.size(); ++j)
    for (const ImagePoint& p : z.views[j].points)
      worst = std::max(
          worst, (Eigen::Vector2d(p.u, p.v) - exact(t.views[j].P, z.phantom.at(p.id))).norm());
  EXPECT_LT(worst, 1e-9);
}

TEST(Simulate, OutlierAndDropFractions) {
  const SimCarm c = random_carm(8);
  SimOptions opt;
  opt.noise_px = 0;
  opt.outlier_fraction = 0.1;
  opt.drop_fraction = 0.2;
  SimTruth t;
  const Dataset d = simulate(c, opt, &t);
  std::size_t kept = 0, outliers = 0, dropped = 0, in_front = 0;
  Eigen::Vector2d mean_dir = Eigen::Vector2d::Zero();
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const SimViewTruth& vt = t.views[j];
    const std::set<int> out(vt.outlier_ids.begin(), vt.outlier_ids.end());
    EXPECT_EQ(out.size(), vt.outlier_ids.size());
    for (const ImagePoint& p : d.views[j].points) {
      const Eigen::Vector2d disp = Eigen::Vector2d(p.u, p.v) - exact(vt.P, d.phantom.at(p.id));
      if (out.count(p.id)) {
        EXPECT_GE(disp.norm(), opt.outlier_min_px - 1e-9);
        EXPECT_LE(disp.norm(), opt.outlier_max_px + 1e-9);
        mean_dir += disp.normalized();
      } else {
        EXPECT_LT(disp.norm(), 1e-9);
      }
    }
    kept += d.views[j].points.size();
    outliers += out.size();
    dropped += vt.n_dropped;
    in_front += d.phantom.size() - vt.n_behind;
  }
  const double f_out = double(outliers) / kept, f_drop = double(dropped) / in_front;
  EXPECT_NEAR(f_out, 0.1, 0.01) << outliers << " of " << kept;
  EXPECT_NEAR(f_drop, 0.2, 0.01) << dropped << " of " << in_front;
  EXPECT_LT((mean_dir / outliers).norm(), 0.1);  // random directions
}

TEST(Simulate, PlateSeriesSatisfiesLinearRelation) {
  for (const SimCarm& c : {default_carm(), random_carm(31), random_carm(32, {true, false})}) {
    SimOptions opt;
    opt.noise_px = 0;
    opt.sids = {};
    opt.plate_series = true;
    SimTruth t;
    const Dataset d = simulate(c, opt, &t);
    ASSERT_EQ(d.views.size(), opt.plate_sids.size());
    // Per view: the least-squares similarity u = aX - bY + tx, v = bX + aY + ty, m = |(a, b)|.
    const double k = c.k_px_per_mm(), eps = c.plate_eps_mm(), cc = k * c.delta_mm;
    Eigen::MatrixXd A(d.views.size(), 3);
    Eigen::VectorXd rhs(d.views.size());
    for (std::size_t j = 0; j < d.views.size(); ++j) {
      const DatasetView& v = d.views[j];
      EXPECT_EQ(v.setup, Setup::PlateOnDetector);
      const PlateSimilarity s = plate_similarity(v, d.phantom);
      EXPECT_LT(s.residual_px, 1e-8);  // exactly a similarity
      const double m = s.scale();
      const double sid = v.sid_mm;
      EXPECT_NEAR(k * sid - m * eps + cc, m * sid, 1e-9 * m * sid);  // (31)
      EXPECT_NEAR(s.angle_rad() / kDeg, c.plate.theta_deg, 1e-9);
      A.row(j) << sid, -m, 1;
      rhs(j) = m * sid;
    }
    // Solving (31) over the series gives back the truth.
    const Eigen::Vector3d sol = A.colPivHouseholderQr().solve(rhs);
    EXPECT_NEAR(sol(0), k, 1e-9 * k);
    EXPECT_NEAR(sol(1), eps, 1e-6);
    EXPECT_NEAR(sol(2) / sol(0), c.delta_mm, 1e-6);
  }
}

TEST(Simulate, PointsOutsideOrBehindAreDropped) {
  SimCarm c = default_carm();
  c.sag.cu = 880;  // the board now runs off the right edge
  SimOptions opt;
  opt.noise_px = 0;
  opt.phantom[100000] = Vec3(0, 0, -5000);  // far behind the source of the (0, 0) view
  opt.orientations = {{0, 0}, {20, -30}, {-30, 10}};
  SimTruth t;
  const Dataset d = simulate(c, opt, &t);
  ASSERT_EQ(d.views.size(), 3u);
  int outside_total = 0;
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const SimViewTruth& vt = t.views[j];
    std::set<int> expected;
    for (const auto& [id, X] : opt.phantom) {
      Eigen::Vector2d uv;
      if (!project(vt.P, X, &uv)) continue;
      if (uv.x() >= -0.5 && uv.x() <= 1023.5 && uv.y() >= -0.5 && uv.y() <= 1023.5)
        expected.insert(id);
    }
    std::set<int> got;
    for (const ImagePoint& p : d.views[j].points) {
      got.insert(p.id);
      EXPECT_TRUE(p.u >= -0.5 && p.u <= 1023.5 && p.v >= -0.5 && p.v <= 1023.5);
    }
    EXPECT_EQ(got, expected) << "view " << j;
    EXPECT_EQ(vt.n_behind + vt.n_outside + int(got.size()), int(opt.phantom.size()));
    outside_total += vt.n_outside;
  }
  EXPECT_GT(outside_total, 100);
  EXPECT_EQ(t.views[0].n_behind, 1);

  // A view that keeps fewer than 6 points is left out, with a warning.
  SimOptions far;
  far.phantom = {{1, Vec3(3000, 0, 0)}, {2, Vec3(3010, 0, 0)}};
  far.orientations = {{0, 0}};
  SimTruth ft;
  const Dataset fd = simulate(default_carm(), far, &ft);
  EXPECT_TRUE(fd.views.empty());
  EXPECT_EQ(ft.omitted.size(), 1u);
  ASSERT_EQ(fd.warnings.size(), 1u);
  EXPECT_NE(fd.warnings[0].find("omitted"), std::string::npos);
}

TEST(Simulate, OptionsValidate) {
  auto throws = [](auto mutate) {
    SimOptions o;
    mutate(o);
    EXPECT_THROW(simulate(default_carm(), o), std::invalid_argument);
  };
  throws([](SimOptions& o) { o.noise_px = -1; });
  throws([](SimOptions& o) { o.drop_fraction = 1.5; });
  throws([](SimOptions& o) { o.outlier_fraction = std::nan(""); });
  throws([](SimOptions& o) { o.sids = {0.0}; });
  throws([](SimOptions& o) { o.orientations.clear(); });
  throws([](SimOptions& o) { o.plate_series = true, o.plate_sids = {900, 1000}; });
  throws([](SimOptions& o) { o.min_view_points = 3; });
}

TEST(Truth, JsonHoldsTheTruth) {
  SimOptions opt;
  opt.outlier_fraction = 0.05;
  opt.plate_series = true;
  const SimCarm c = random_carm(13, {true, false});
  SimTruth t;
  const Dataset d = simulate(c, opt, &t);
  std::unique_ptr<cJSON, decltype(&cJSON_Delete)> j(cJSON_Parse(truth_to_json(t).c_str()),
                                                    &cJSON_Delete);
  ASSERT_TRUE(j);
  const cJSON* views = cJSON_GetObjectItem(j.get(), "views");
  ASSERT_EQ(cJSON_GetArraySize(views), int(d.views.size()));
  for (int v : {0, 17, int(d.views.size()) - 1}) {
    const cJSON* jv = cJSON_GetArrayItem(views, v);
    const cJSON* P = cJSON_GetObjectItem(jv, "P");
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 4; ++col)
        EXPECT_EQ(cJSON_GetArrayItem(cJSON_GetArrayItem(P, r), col)->valuedouble,
                  t.views[v].P(r, col));
    EXPECT_EQ(cJSON_GetObjectItem(jv, "sid_mm")->valuedouble, d.views[v].sid_mm);
    EXPECT_EQ(cJSON_GetObjectItem(jv, "u0_px")->valuedouble, t.views[v].u0);
    EXPECT_EQ(cJSON_GetArraySize(cJSON_GetObjectItem(jv, "outlier_ids")),
              int(t.views[v].outlier_ids.size()));
  }
  const cJSON* carm = cJSON_GetObjectItem(j.get(), "carm");
  EXPECT_EQ(cJSON_GetObjectItem(carm, "r_mm")->valuedouble, c.kin.r);
  EXPECT_EQ(cJSON_GetObjectItem(carm, "delta_mm")->valuedouble, c.delta_mm);
  EXPECT_EQ(cJSON_GetObjectItem(carm, "seed")->valuedouble, 13.0);
  EXPECT_TRUE(cJSON_IsTrue(cJSON_GetObjectItem(carm, "roll90")));
  EXPECT_EQ(cJSON_GetObjectItem(cJSON_GetObjectItem(carm, "plate"), "eps_mm")->valuedouble,
            c.plate_eps_mm());
}

#ifdef CARM_SIM_EXE
TEST(Cli, WritesDatasetTruthAndHoldout) {
  const std::string dir = ::testing::TempDir() + "carm_sim_cli_" + std::to_string(::getpid());
  const std::string cmd =
      std::string(CARM_SIM_EXE) + " -o " + dir +
      " --random --seed 4 --sid 900,1200 --plate-series --holdout --outliers 0.01"
      " > " +
      dir + ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Dataset d = read_dataset(dir + "/dataset.json");
  EXPECT_EQ(d.views.size(), 2 * 56u + 6u);
  EXPECT_EQ(d.views.back().setup, Setup::PlateOnDetector);
  const Dataset h = read_dataset(dir + "/holdout.json");
  EXPECT_EQ(h.views.size(), 2 * 20u);
  std::ifstream f(dir + "/truth.json");
  std::stringstream ss;
  ss << f.rdbuf();
  std::unique_ptr<cJSON, decltype(&cJSON_Delete)> j(cJSON_Parse(ss.str().c_str()), &cJSON_Delete);
  ASSERT_TRUE(j);
  EXPECT_EQ(cJSON_GetArraySize(cJSON_GetObjectItem(j.get(), "views")), int(d.views.size()));
  EXPECT_EQ(
      cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(j.get(), "holdout"), "views")),
      40);
  // The same C-arm and options through the API give the same file.
  SimOptions opt;
  opt.seed = 4;
  opt.sids = {900, 1200};
  opt.plate_series = true;
  opt.outlier_fraction = 0.01;
  Dataset api = simulate(random_carm(4), opt);
  api.path = d.path;
  EXPECT_EQ(dataset_to_json(api, "x"), dataset_to_json(d, "x"));
  // A bad option is a usage error (status 2), not a crash.
  const std::string bad =
      std::string(CARM_SIM_EXE) + " -o " + dir + " --noise abc > /dev/null 2>&1";
  const int st = std::system(bad.c_str());
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 2);
  std::system(("rm -rf " + dir + " " + dir + ".log").c_str());
}
#endif

}  // namespace
}  // namespace carm::fit
