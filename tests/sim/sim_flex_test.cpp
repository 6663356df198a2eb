// The gravity flex of tools/sim/gravity_flex.hpp against truth it did not produce: the
// rigid chain's golden output (flex off must not change a byte), the geometry of the
// flexed matrices measured back from P alone (camera centre, detector plane), and the
// dataset's points re-projected with the truth file's matrices.
#include <cjson/cJSON.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "dataset/dataset.hpp"
#include "plate_similarity.hpp"
#include "sim/sim.hpp"

namespace carm::fit {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// A 3x4 camera taken apart from its numbers alone: K (upper triangular, K(2,2) = 1, positive
// diagonal), R (world -> camera) and the centre C (P C = 0). RQ by Gram-Schmidt from the
// last row up, written here so that nothing of tools/sim is reused.
struct Decomposed {
  Mat3 K, R;
  Vec3 C;
};

Decomposed decompose(const Mat34& P) {
  const Mat3 M = P.leftCols<3>();
  Decomposed d;
  d.C = -M.inverse() * P.col(3);
  const Vec3 m3 = M.row(2).transpose(), m2 = M.row(1).transpose(), m1 = M.row(0).transpose();
  const double k33 = m3.norm();
  const Vec3 r3 = m3 / k33;
  const double k23 = m2.dot(r3);
  const Vec3 q2 = m2 - k23 * r3;
  const double k22 = q2.norm();
  const Vec3 r2 = q2 / k22;
  const double k13 = m1.dot(r3), k12 = m1.dot(r2);
  const Vec3 q1 = m1 - k13 * r3 - k12 * r2;
  const double k11 = q1.norm();
  const Vec3 r1 = q1 / k11;
  d.R.row(0) = r1.transpose();
  d.R.row(1) = r2.transpose();
  d.R.row(2) = r3.transpose();
  d.K << k11, k12, k13, 0, k22, k23, 0, 0, k33;
  d.K /= k33;
  return d;
}

double angle_deg(const Mat3& A, const Mat3& B) {
  const double c = std::clamp(((A * B.transpose()).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) / kDeg;
}

// What the flex did to one view, measured by comparing the bent and the rigid matrices.
struct Measured {
  double source_mm;           // |C_bent - C_rigid|
  double tilt_deg;            // rotation between the two cameras (the panel's tilt)
  double distance_mm;         // f_bent * pitch - (sid + delta): source-to-panel change
  double aspect, skew_px;     // of the bent K: a rigid flat panel keeps 1 and 0
  Vec3 source_cam, tilt_cam;  // the same as vectors in the rigid imaging frame (mm, rad)
};

Measured measure(const SimCarm& bent, double alpha, double beta, double sid) {
  SimCarm rigid = bent;
  rigid.flex.enabled = false;
  const Decomposed b = decompose(bent.P(alpha, beta, sid));
  const Decomposed r = decompose(rigid.P(alpha, beta, sid));
  Measured m;
  m.source_mm = (b.C - r.C).norm();
  m.tilt_deg = angle_deg(b.R, r.R);
  m.distance_mm = b.K(0, 0) * bent.pixel_pitch_mm - (sid + bent.delta_mm);
  m.aspect = b.K(1, 1) / b.K(0, 0);
  m.skew_px = b.K(0, 1);
  m.source_cam = r.R * (b.C - r.C);
  const Eigen::AngleAxisd turn(Mat3(r.R * b.R.transpose()));
  m.tilt_cam = turn.angle() * turn.axis();
  return m;
}

struct Range {
  double lo = 1e300, hi = -1e300, sum = 0;
  int n = 0;
  void add(double x) { lo = std::min(lo, x), hi = std::max(hi, x), sum += x, ++n; }
  double span() const { return hi - lo; }
  double mean() const { return sum / n; }
};

std::vector<Orientation> wide_alpha_sweep(double step_deg) {
  std::vector<Orientation> g;
  for (double a = -100.0; a <= 100.0 + 1e-9; a += step_deg) g.push_back({a, 0.0});
  return g;
}

// FNV-1a, 64 bit: a fingerprint of the exact text, no dependency.
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

struct Golden {
  std::uint64_t dataset, truth;
};

Golden fingerprint(const SimCarm& c, const SimOptions& opt) {
  SimTruth t, h;
  const Dataset d = simulate(c, opt, &t);
  SimOptions hopt = opt;
  hopt.orientations = paper_holdout_grid();
  hopt.plate_series = false;
  hopt.seed = opt.seed + 1;
  simulate(c, hopt, &h);
  return {fnv1a(dataset_to_json(d, "golden")), fnv1a(truth_to_json(t, &h))};
}

// Flex off (the default) must leave datasets and truth files byte-identical to the rigid
// simulator's. The fingerprints were taken with the simulator before the flex existed
// (commit b36b1e0, this machine's glibc libm); a different libm may change the last bits
// of sin/cos and so these numbers: regenerate them from that commit, not from this code.
TEST(FlexOff, ByteIdenticalToTheRigidSimulator) {
  SimOptions a;
  a.sids = {1000, 1150};
  a.plate_series = true;
  SimOptions b;
  b.seed = 8;
  b.noise_px = 0.5;
  b.outlier_fraction = 0.02;
  b.drop_fraction = 0.1;
  const Golden ga = fingerprint(default_carm(), a);
  const Golden gb = fingerprint(random_carm(8, {true, true}), b);
  EXPECT_EQ(ga.dataset, 0x4577bf8ff6eeb8b7ULL);
  EXPECT_EQ(ga.truth, 0xe80d683a53373231ULL);
  EXPECT_EQ(gb.dataset, 0x9b37fec8bc6a7018ULL);
  EXPECT_EQ(gb.truth, 0x1b5277ae98828852ULL);
  // And the same C-arms with flex on are different files (the fingerprint can fail).
  SimCarm bent = default_carm();
  bent.flex = default_gravity_flex();
  EXPECT_NE(fingerprint(bent, a).truth, ga.truth);
}

// The closed-form quarter-arc compliance against a second method: integrate the arc's
// curvature and twist along its length (rotation increments under the tip load) and sum
// each increment's rotation about the tip, with no energy method and no closed integrals.
TEST(QuarterArc, ClosedFormMatchesIntegratedDeformation) {
  const double R = 600.0, EI_in = 2.0, EI_out = 3.0, GJ = 2.5, W = 1.0;
  const double k_in = W * R * R * R / EI_in, k_out = W * R * R * R / EI_out;
  const auto C = quarter_arc_compliance(R, k_in, k_out, EI_out / GJ);
  const int n = 20000;
  const Vec3 tip(0.0, 0.0, R);  // (x, y, z): the arc runs from (0, -R, 0) to (0, 0, R)
  for (int load = 0; load < 3; ++load) {
    const Vec3 F = W * Vec3::Unit(load);
    Vec3 shift = Vec3::Zero(), tilt = Vec3::Zero();
    for (int i = 0; i < n; ++i) {
      const double th = (i + 0.5) * (kPi / 2) / n, ds = R * (kPi / 2) / n;
      const Vec3 q(0.0, -R * std::cos(th), R * std::sin(th));
      const Vec3 t(0.0, std::sin(th), std::cos(th));  // tangent
      const Vec3 nrm = t.cross(Vec3::UnitX());        // in-plane normal
      const Vec3 M = (tip - q).cross(F);              // moment of the tip load at q
      // Bending about x (in plane), about the in-plane normal (out of plane), twist about t.
      const Vec3 dphi =
          (M.x() / EI_in * Vec3::UnitX() + M.dot(nrm) / EI_out * nrm + M.dot(t) / GJ * t) * ds;
      tilt += dphi;
      shift += dphi.cross(tip - q);
    }
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(C(r, load), shift(r), 1e-6 * k_in) << "shift " << r << " load " << load;
      EXPECT_NEAR(C(3 + r, load), tilt(r), 1e-6 * k_in / R) << "tilt " << r << " load " << load;
    }
  }
  // Maxwell-Betti: the force-displacement block is symmetric.
  EXPECT_NEAR(C(1, 2), C(2, 1), 1e-12 * k_in);
}

// The largest distance of a set of vectors from their mean: the part of a deflection that a
// constant offset (which the rigid chain absorbs) cannot explain.
double spread(const std::vector<Vec3>& v) {
  Vec3 mean = Vec3::Zero();
  for (const Vec3& x : v) mean += x / double(v.size());
  double s = 0;
  for (const Vec3& x : v) s = std::max(s, (x - mean).norm());
  return s;
}

// The magnitudes docs/simulator.md states, measured from P alone: over the paper's 56 views
// and over a wide primary sweep (alpha -100..100 deg, beta 0), at SID 1000.
TEST(FlexMagnitudes, AsDocumented) {
  const SimCarm c = default_flex_carm();
  for (int pass = 0; pass < 2; ++pass) {
    const std::vector<Orientation> grid = pass == 0 ? paper_grid() : wide_alpha_sweep(5.0);
    Range src, tilt, dist, aspect, skew;
    std::vector<Vec3> src_v, tilt_v;
    for (const Orientation& o : grid) {
      const Measured m = measure(c, o.alpha_deg, o.beta_deg, 1000.0);
      src_v.push_back(m.source_cam);
      tilt_v.push_back(m.tilt_cam / kDeg);
      src.add(m.source_mm);
      tilt.add(m.tilt_deg);
      dist.add(m.distance_mm);
      aspect.add(m.aspect - 1.0);
      skew.add(m.skew_px);
    }
    std::printf(
        "%s: source shift %.2f..%.2f mm, detector tilt %.3f..%.3f deg, "
        "distance change %.2f..%.2f mm (span %.2f); about the mean: source %.2f mm, "
        "tilt %.3f deg\n",
        pass == 0 ? "paper grid" : "wide sweep", src.lo, src.hi, tilt.lo, tilt.hi, dist.lo, dist.hi,
        dist.span(), spread(src_v), spread(tilt_v));
    // A rigid flat panel with square pixels: no aspect, no skew (to rounding).
    EXPECT_LT(std::max(std::fabs(aspect.lo), std::fabs(aspect.hi)), 1e-12);
    EXPECT_LT(std::max(std::fabs(skew.lo), std::fabs(skew.hi)), 1e-9);
    // The documented bands [lo, hi]: pass 0 the paper grid, pass 1 the wide sweep (the
    // real run's distance changes by 41 mm over 197 deg).
    const double bands[2][5][2] = {{{2, 4}, {1, 3}, {0.4, 0.8}, {0.2, 0.6}, {6, 12}},
                                   {{2, 4}, {2, 4}, {0.4, 1.0}, {0.4, 1.0}, {30, 45}}};
    const double got[5] = {src.hi, spread(src_v), tilt.hi, spread(tilt_v), dist.span()};
    const char* what[5] = {"largest source shift mm", "source shift about its mean mm",
                           "largest detector tilt deg", "detector tilt about its mean deg",
                           "span of the distance change mm"};
    for (int i = 0; i < 5; ++i) {
      EXPECT_GE(got[i], bands[pass][i][0]) << what[i] << " pass " << pass;
      EXPECT_LE(got[i], bands[pass][i][1]) << what[i] << " pass " << pass;
    }
    // Not zero-mean: the gantry is bent at every orientation, so the mean deflection is
    // part of what a rigid chain fitted to it absorbs.
    EXPECT_LT(dist.mean(), -10.0);
  }
  // The deflection scales with --flex-scale; the source's shift is exactly linear.
  const SimCarm twice = default_flex_carm(2.0);
  for (const Orientation& o : {Orientation{-30, 20}, Orientation{25, -45}, Orientation{80, 0}}) {
    EXPECT_NEAR(measure(twice, o.alpha_deg, o.beta_deg, 1000).source_mm,
                2 * measure(c, o.alpha_deg, o.beta_deg, 1000).source_mm, 1e-9);
  }
  // Scale 0 is the rigid chain.
  const SimCarm none = default_flex_carm(0.0);
  SimCarm rigid = default_carm();
  for (const Orientation& o : paper_grid())
    EXPECT_LT(
        (none.P(o.alpha_deg, o.beta_deg, 1000) - rigid.P(o.alpha_deg, o.beta_deg, 1000)).norm(),
        1e-12 * rigid.P(o.alpha_deg, o.beta_deg, 1000).norm());
}

// Smooth in the angles (second differences over 1 deg steps are tiny), and not exactly a
// low-order trigonometric series in alpha because of the slide's play: with the play
// removed, order 1 in (cos alpha, sin alpha) fits the distance change at beta = 0 to
// rounding, with it even order 4 does not.
TEST(FlexShape, SmoothButInNoFiniteBasis) {
  const std::vector<Orientation> sweep = wide_alpha_sweep(1.0);
  auto distances = [&](const SimCarm& c) {
    std::vector<double> d;
    for (const Orientation& o : sweep) d.push_back(measure(c, o.alpha_deg, 0.0, 1000).distance_mm);
    return d;
  };
  auto trig_residual = [&](const std::vector<double>& d, int order) {
    Eigen::MatrixXd A(d.size(), 1 + 2 * order);
    Eigen::VectorXd y(d.size());
    for (std::size_t i = 0; i < d.size(); ++i) {
      const double a = sweep[i].alpha_deg * kDeg;
      A(i, 0) = 1.0;
      for (int k = 1; k <= order; ++k)
        A(i, 2 * k - 1) = std::cos(k * a), A(i, 2 * k) = std::sin(k * a);
      y(i) = d[i];
    }
    const Eigen::VectorXd x = A.colPivHouseholderQr().solve(y);
    return (A * x - y).cwiseAbs().maxCoeff();
  };
  const SimCarm c = default_flex_carm();
  const std::vector<double> d = distances(c);
  double second = 0;
  for (std::size_t i = 1; i + 1 < d.size(); ++i)
    second = std::max(second, std::fabs(d[i + 1] - 2 * d[i] + d[i - 1]));
  EXPECT_LT(second, 0.05);  // mm per (1 deg)^2: smooth
  EXPECT_GT(second, 1e-4);  // and it does bend
  SimCarm no_play = c;
  no_play.flex.slide_play_mm = 0;
  no_play.flex.gravity_tilt_deg = 0;  // tilt couples beta-like terms in; keep alpha pure
  EXPECT_LT(trig_residual(distances(no_play), 1), 0.02);
  const double with_play = trig_residual(d, 4);
  std::printf("max residual of order-4 trig fit to the distance change: %.3f mm\n", with_play);
  EXPECT_GT(with_play, 0.05);
}

// The rigid chain of the same C-arm (flex off) misses the bent one by the documented
// pixels; measured by projecting the board with both truths.
TEST(FlexMagnitudes, RigidChainMissesTheBentCarm) {
  const SimCarm bent = default_flex_carm();
  SimCarm rigid = bent;
  rigid.flex.enabled = false;
  const std::map<int, Vec3> board = paper_board();
  double sum2 = 0, worst = 0;
  int n = 0;
  for (const Orientation& o : paper_grid()) {
    const Mat34 Pb = bent.P(o.alpha_deg, o.beta_deg, 1000),
                Pr = rigid.P(o.alpha_deg, o.beta_deg, 1000);
    for (const auto& [id, X] : board) {
      const Vec3 hb = Pb.leftCols<3>() * X + Pb.col(3), hr = Pr.leftCols<3>() * X + Pr.col(3);
      const double e = (hb.head<2>() / hb.z() - hr.head<2>() / hr.z()).norm();
      sum2 += e * e, worst = std::max(worst, e), ++n;
    }
  }
  const double rms = std::sqrt(sum2 / n);
  std::printf("rigid chain vs bent C-arm, paper grid: rms %.1f px, max %.1f px\n", rms, worst);
  EXPECT_GT(rms, 10.0);
  EXPECT_LT(worst, 60.0);
}

// The plate lies on the panel and moves with it: its image is still exactly a similarity
// (plate parallel to the image plane), and the paper's relation (31) over the series still
// gives k = 1 / pitch exactly; its delta becomes that of the bent distance at the plate's
// orientation, not the rigid delta.
TEST(FlexPlate, SeriesStaysASimilarityAndMeasuresTheBentDistance) {
  SimCarm c = default_flex_carm();
  c.plate.alpha_deg = 20, c.plate.beta_deg = -15;  // a bent, tilted panel
  SimOptions opt;
  opt.noise_px = 0;
  opt.sids = {};
  opt.plate_series = true;
  SimTruth t;
  const Dataset d = simulate(c, opt, &t);
  Eigen::MatrixXd A(d.views.size(), 3);
  Eigen::VectorXd rhs(d.views.size());
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const DatasetView& v = d.views[j];
    const PlateSimilarity sim = plate_similarity(v, d.phantom);
    EXPECT_LT(sim.residual_px, 1e-8) << "view " << j;
    const double m = sim.scale();
    A.row(j) << v.sid_mm, -m, 1;
    rhs(j) = m * v.sid_mm;
  }
  const Eigen::Vector3d sol = A.colPivHouseholderQr().solve(rhs);
  EXPECT_NEAR(sol(0), c.k_px_per_mm(), 1e-9 * c.k_px_per_mm());
  // The bent distance f pitch = a sid + b: the tilted panel's normal has the component
  // a = cos(tilt) < 1 along the rigid beam, and (31) sees b / a as its delta.
  Eigen::MatrixXd L(t.views.size(), 2);
  Eigen::VectorXd dist(t.views.size());
  for (std::size_t j = 0; j < t.views.size(); ++j) {
    L.row(j) << t.views[j].sid_mm, 1.0;
    dist(j) = t.views[j].f * c.pixel_pitch_mm;
  }
  const Eigen::Vector2d line = L.colPivHouseholderQr().solve(dist);
  EXPECT_LT((L * line - dist).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(1.0 - line(0), 1e-6);
  EXPECT_LT(1.0 - line(0), 1e-3);
  EXPECT_NEAR(sol(2) / sol(0), line(1) / line(0), 1e-6);
  EXPECT_GT(std::fabs(line(1) / line(0) - c.delta_mm), 10.0);  // the flex is there to be seen
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

Mat34 json_P(const cJSON* view) {
  const cJSON* P = cJSON_GetObjectItem(view, "P");
  Mat34 M;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      M(r, c) = cJSON_GetArrayItem(cJSON_GetArrayItem(P, r), c)->valuedouble;
  return M;
}

// End to end: carm-sim --flex writes a dataset whose points are the truth file's P applied
// to the board, to the noise level, in the motion, plate and held-out views.
#ifdef CARM_SIM_EXE
TEST(FlexCli, DatasetAndTruthAgree) {
  const std::string dir = ::testing::TempDir() + "carm_sim_flex_" + std::to_string(::getpid());
  const std::string cmd = std::string(CARM_SIM_EXE) + " -o " + dir +
                          " --flex --flex-scale 1.5 --noise 0.2 --plate-series --holdout > " + dir +
                          ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::unique_ptr<cJSON, decltype(&cJSON_Delete)> j(cJSON_Parse(slurp(dir + "/truth.json").c_str()),
                                                    &cJSON_Delete);
  ASSERT_TRUE(j);
  const cJSON* flex = cJSON_GetObjectItem(cJSON_GetObjectItem(j.get(), "carm"), "flex");
  ASSERT_TRUE(flex) << "the flex parameters are the truth's provenance";
  EXPECT_EQ(cJSON_GetObjectItem(flex, "scale")->valuedouble, 1.5);
  for (const bool held : {false, true}) {
    const Dataset d = read_dataset(dir + (held ? "/holdout.json" : "/dataset.json"));
    const cJSON* views =
        cJSON_GetObjectItem(held ? cJSON_GetObjectItem(j.get(), "holdout") : j.get(), "views");
    ASSERT_EQ(cJSON_GetArraySize(views), int(d.views.size()));
    double sum2 = 0;
    int n = 0, plate = 0;
    for (std::size_t v = 0; v < d.views.size(); ++v) {
      const cJSON* jv = cJSON_GetArrayItem(views, int(v));
      ASSERT_TRUE(cJSON_GetObjectItem(jv, "flex"));
      const Mat34 P = json_P(jv);
      plate += d.views[v].setup == Setup::PlateOnDetector;
      for (const auto& pt : d.views[v].points) {
        const Vec3 X = d.phantom.at(pt.id);
        const Vec3 h = P.leftCols<3>() * X + P.col(3);
        sum2 += std::pow(pt.u - h.x() / h.z(), 2) + std::pow(pt.v - h.y() / h.z(), 2);
        n += 2;
      }
    }
    EXPECT_EQ(plate, held ? 0 : 6);
    // Per-coordinate rms of the residual = the noise sigma (0.2 px), to sampling error.
    EXPECT_NEAR(std::sqrt(sum2 / n), 0.2, 0.01) << (held ? "holdout" : "dataset");
  }
  std::system(("rm -rf " + dir + " " + dir + ".log").c_str());
}
#endif

}  // namespace
}  // namespace carm::fit
