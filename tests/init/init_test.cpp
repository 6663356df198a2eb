// initialize() against the known truth of the in-test generator (synth.hpp).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>

#include "init/initialize.hpp"
#include "synth.hpp"

namespace carm::fit {
namespace {

using test::angle_deg;
using test::make_carm;
using test::paper_grid;
using test::synth_dataset;
using test::SynthCarm;

constexpr double kSid = 1200.0;

// Tolerances of the brief at 0.1 px noise, 56 views.
constexpr double kRTolRel = 0.01;
constexpr double kEacTolDeg = 0.2;
constexpr double kAxisTolDeg = 0.2;
constexpr double kPTolMm = 3.0;
constexpr double kFTolRel = 0.005;

struct Errors {
  double r_rel, eac_deg, a_deg, p_mm, f_rel, e0_deg, e0_mm;
};

Errors errors(const InitResult& res, const SynthCarm& c) {
  const Kinematics &k = res.kin, &t = c.kin;
  return {std::fabs(k.r - t.r) / t.r,
          angle_deg(k.Eac, t.Eac),
          angle_deg(k.a, t.a),
          (k.p - t.p).norm(),
          std::fabs(res.f_px - c.f_px) / c.f_px,
          angle_deg(k.E0_R, t.E0_R),
          (k.E0_t - t.E0_t).norm()};
}

void expect_close_to_truth(const InitResult& res, const SynthCarm& c) {
  const Errors e = errors(res, c);
  EXPECT_LT(e.r_rel, kRTolRel) << "r " << res.kin.r << " vs " << c.kin.r;
  EXPECT_LT(e.eac_deg, kEacTolDeg);
  EXPECT_LT(e.a_deg, kAxisTolDeg) << "a " << res.kin.a.transpose() << " vs " << c.kin.a.transpose();
  EXPECT_LT(e.p_mm, kPTolMm) << "p " << res.kin.p.transpose() << " vs " << c.kin.p.transpose();
  EXPECT_LT(e.f_rel, kFTolRel);
  EXPECT_LT(e.e0_deg, 0.3);
  EXPECT_LT(e.e0_mm, 10.0);  // the source position: its depth trades against f
  EXPECT_FALSE(res.r_held);
  EXPECT_FALSE(res.axis_held);
}

// The reprojection RMS of the initial chain with Zhang's f and pp: a starting point that
// the solver can use, whatever was held.
double chain_rms_px(const InitResult& res, const Dataset& d) {
  double ss = 0;
  std::size_t n = 0;
  for (std::size_t j = 0; j < res.views.size(); ++j) {
    const DatasetView& v = d.views[res.views[j]];
    const Mat4 T = T_w_cam(res.kin, v.alpha_deg, v.beta_deg);
    const Mat3 R = T.topLeftCorner<3, 3>().transpose();
    const Vec3 t = -R * T.topRightCorner<3, 1>();
    for (const ImagePoint& p : v.points) {
      const Vec3 Xc = R * d.phantom.at(p.id) + t;
      const double u = res.f_px * Xc.x() / Xc.z() + res.pp[j].x();
      const double w = res.f_px * Xc.y() / Xc.z() + res.pp[j].y();
      ss += (u - p.u) * (u - p.u) + (w - p.v) * (w - p.v);
      ++n;
    }
  }
  return std::sqrt(ss / double(n));
}

TEST(Initialize, RecoversTruthOnSeveralSeeds) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SynthCarm c = make_carm(seed);
    const Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 100 + seed);
    const InitResult res = initialize(d, kSid);
    EXPECT_EQ(res.views.size(), 56u);
    EXPECT_LT(res.zhang_rms_px, 0.2);
    expect_close_to_truth(res, c);
    EXPECT_LT(chain_rms_px(res, d), 3.0);
  }
}

TEST(Initialize, GrossOutliersAreDropped) {
  const SynthCarm c = make_carm(20);
  Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 1520);
  std::mt19937_64 gen(20);
  int moved = 0;
  for (DatasetView& v : d.views)
    for (ImagePoint& p : v.points)
      if (gen() % 50 == 0) {  // 2 % of the points moved by 8-20 px
        const double ang = double(gen() % 360) * 3.14159265358979 / 180, len = 8 + gen() % 13;
        p.u += len * std::cos(ang);
        p.v += len * std::sin(ang);
        ++moved;
      }
  const InitResult res = initialize(d, kSid);
  EXPECT_GE(res.zhang_rejected, moved * 9 / 10);
  EXPECT_LE(res.zhang_rejected, moved + moved / 10 + 5);
  EXPECT_LT(res.zhang_rms_px, 0.2);
  expect_close_to_truth(res, c);
  InitOptions keep_all;
  keep_all.zhang_reject_sigmas = 0;
  EXPECT_EQ(initialize(d, kSid, keep_all).zhang_rejected, 0);
}

TEST(Initialize, DetectorRolledBy90Degrees) {
  for (std::uint64_t seed : {5u, 6u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SynthCarm c = make_carm(seed, /*roll90=*/true);
    const Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 200 + seed);
    expect_close_to_truth(initialize(d, kSid), c);
  }
}

TEST(Initialize, NegativeSenseAlphaAxis) {
  for (std::uint64_t seed : {7u, 8u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SynthCarm c = make_carm(seed, false, /*negative_alpha=*/true);
    ASSERT_LT(c.kin.a.y(), 0.0);
    const Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 300 + seed);
    const InitResult res = initialize(d, kSid);
    EXPECT_LT(res.kin.a.y(), 0.0);
    expect_close_to_truth(res, c);
  }
}

TEST(Initialize, RollAndNegativeAlphaTogether) {
  const SynthCarm c = make_carm(9, true, true);
  const Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 409);
  expect_close_to_truth(initialize(d, kSid), c);
}

TEST(Initialize, NoAlphaZeroViews) {
  const SynthCarm c = make_carm(10);
  test::Grid g;
  for (const auto& ab : paper_grid())
    if (ab.first != 0) g.push_back(ab);
  const Dataset d = synth_dataset(c, g, kSid, 0.1, 510);
  const InitResult res = initialize(d, kSid);
  expect_close_to_truth(res, c);
  EXPECT_FALSE(res.notes.empty());
}

TEST(Initialize, PrincipalPointWobbleStaysUsable) {
  SynthCarm c = make_carm(11);
  c.pp_wobble_px = 3.0;  // the M1 situation: pp moves with the orientation
  const Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 611);
  const InitResult res = initialize(d, kSid);
  const Errors e = errors(res, c);
  // Constant-pp Zhang absorbs the wobble into the extrinsics: looser, still a good start.
  EXPECT_LT(e.r_rel, 0.02);
  EXPECT_LT(e.eac_deg, 0.5);
  EXPECT_LT(e.a_deg, 0.5);
  EXPECT_LT(e.p_mm, 10.0);
  EXPECT_LT(e.f_rel, 0.01);
}

TEST(Initialize, BetaNeverChangesHoldsRAndEac) {
  const SynthCarm c = make_carm(12);
  test::Grid g;
  for (double a : {-30, -20, -10, 0, 10, 20, 30}) g.emplace_back(a, 10.0);
  const Dataset d = synth_dataset(c, g, kSid, 0.1, 712);
  const InitResult res = initialize(d, kSid);
  EXPECT_TRUE(res.r_held);
  EXPECT_FALSE(res.axis_held);
  // r is held at the sources' distance to where the central rays meet: computed here from
  // the true chain (its cameras' z axes are the central rays).
  std::vector<Ray> rays;
  for (const auto& o : g) {
    const Mat4 T = T_w_cam(c.kin, o.first, o.second);
    rays.push_back({T.topRightCorner<3, 1>(), T.block<3, 1>(0, 2)});
  }
  const Vec3 iso = rays_centre(rays);
  double dist = 0;
  for (const Ray& r : rays) dist += (iso - r.origin).dot(r.direction) / double(rays.size());
  std::printf("  held r %.1f mm, true source-isocentre distance %.1f mm, 0.75 SID %.1f mm\n", res.kin.r,
              dist, 0.75 * kSid);
  EXPECT_NEAR(res.kin.r, dist, 5.0) << "the true sources are " << dist << " mm from the isocentre";
  EXPECT_TRUE(res.kin.Eac.isIdentity(1e-12));
  ASSERT_FALSE(res.notes.empty());
  // What IS determined: the alpha axis direction in the world, and the chain reproduces
  // the images.
  EXPECT_LT(angle_deg(Vec3(res.kin.E0_R * res.kin.a), Vec3(c.kin.E0_R * c.kin.a)), kAxisTolDeg);
  EXPECT_LT(chain_rms_px(res, d), 3.0);
  InitOptions opt;
  opt.r_hold_mm = 777.0;
  EXPECT_DOUBLE_EQ(initialize(d, kSid, opt).kin.r, 777.0);
}

TEST(Initialize, AlphaNeverChangesHoldsTheAxis) {
  const SynthCarm c = make_carm(13);
  test::Grid g;
  for (double b : {-45, -30, -20, -10, 0, 10, 20, 30}) g.emplace_back(0.0, b);
  const Dataset d = synth_dataset(c, g, kSid, 0.1, 813);
  const InitResult res = initialize(d, kSid);
  EXPECT_TRUE(res.axis_held);
  EXPECT_FALSE(res.r_held);
  EXPECT_EQ(res.kin.a, Vec3::UnitY());
  EXPECT_EQ(res.kin.p, Vec3(0, 0, res.kin.r));
  ASSERT_FALSE(res.notes.empty());
  const Errors e = errors(res, c);
  EXPECT_LT(e.r_rel, kRTolRel);
  EXPECT_LT(e.eac_deg, kEacTolDeg);
  EXPECT_LT(chain_rms_px(res, d), 3.0);
}

TEST(Initialize, TooFewViewsThrows) {
  const SynthCarm c = make_carm(14);
  const Dataset d = synth_dataset(c, {{0, 0}, {0, 10}}, kSid, 0.1, 914);
  EXPECT_THROW(initialize(d, kSid), InitError);
  // Views at another SID do not count.
  const Dataset d3 = synth_dataset(c, {{0, 0}, {0, 10}, {10, 0}}, kSid, 0.1, 915);
  EXPECT_THROW(initialize(d3, 1000.0), InitError);
}

TEST(Initialize, MixedSidsWithoutChoiceThrows) {
  const SynthCarm c = make_carm(15);
  Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 1015);
  for (std::size_t j = 0; j < d.views.size(); j += 2) d.views[j].sid_mm = 1000.0;
  EXPECT_THROW(initialize(d, 0.0), InitError);
}

TEST(Initialize, UnknownPointIdThrows) {
  const SynthCarm c = make_carm(16);
  Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 1116);
  d.views[3].points[0].id = 99999;
  EXPECT_THROW(initialize(d, kSid), InitError);
}

TEST(Initialize, NonPlanarPhantomUsesTheGuess) {
  SynthCarm c = make_carm(17);
  c.f_px = kSid / c.pixel_spacing_mm * 1.02;  // the guess is 2 % off
  Dataset d0 = synth_dataset(c, {}, kSid, 0.0, 0);
  // Raise every other row of the board by 20 mm (a stepped phantom), then project.
  Dataset d = d0;
  for (auto& [id, X] : d.phantom)
    if ((id / 27) % 2) X.z() = 20.0;
  {
    std::mt19937_64 gen(1217);
    std::normal_distribution<double> n01(0.0, 1.0);
    for (const auto& [alpha, beta] : paper_grid()) {
      const Mat4 T = T_w_cam(c.kin, alpha, beta);
      const Mat3 R = T.topLeftCorner<3, 3>().transpose();
      const Vec3 t = -R * T.topRightCorner<3, 1>();
      DatasetView v;
      v.alpha_deg = alpha;
      v.beta_deg = beta;
      v.sid_mm = kSid;
      for (const auto& [id, X] : d.phantom) {
        const Vec3 Xc = R * X + t;
        const double u = c.f_px * Xc.x() / Xc.z() + c.pp.x() + 0.1 * n01(gen);
        const double w = c.f_px * Xc.y() / Xc.z() + c.pp.y() + 0.1 * n01(gen);
        if (u < 0 || w < 0 || u > c.width - 1 || w > c.height - 1) continue;
        v.points.push_back({id, u, w});
      }
      d.views.push_back(v);
    }
  }
  const InitResult res = initialize(d, kSid);
  expect_close_to_truth(res, c);
  d.pixel_spacing_mm = 0;
  EXPECT_THROW(initialize(d, kSid), InitError);
}

// carm's Zhang solver against cv::calibrateCamera on the same data: same model, same optimum.
TEST(Initialize, FastZhangMatchesOpenCv) {
  const SynthCarm c = make_carm(19);
  test::Grid g;
  for (double a : {-30, 0, 30})
    for (double b : {-30, 0, 30}) g.emplace_back(a, b);
  const Dataset d = synth_dataset(c, g, kSid, 0.1, 1419);
  InitOptions ocv;
  ocv.zhang_opencv = true;
  const InitResult fast = initialize(d, kSid), slow = initialize(d, kSid, ocv);
  EXPECT_NEAR(fast.f_px, slow.f_px, 1e-3 * fast.f_px);
  EXPECT_NEAR(fast.pp[0].x(), slow.pp[0].x(), 0.5);
  EXPECT_NEAR(fast.pp[0].y(), slow.pp[0].y(), 0.5);
  EXPECT_LE(fast.zhang_rms_px, slow.zhang_rms_px * (1 + 1e-6));
  for (std::size_t j = 0; j < fast.view_R.size(); ++j) {
    EXPECT_LT(angle_deg(fast.view_R[j], slow.view_R[j]), 0.01);
    EXPECT_LT((fast.view_t[j] - slow.view_t[j]).norm(), 1.0);
  }
  EXPECT_LT(angle_deg(fast.kin.Eac, slow.kin.Eac), 0.02);
}

// Prints the time of the stages (the brief's budget: the whole M1 fit < 0.3 s).
TEST(Initialize, TimingOf56Views) {
  const SynthCarm c = make_carm(18);
  const Dataset d = synth_dataset(c, paper_grid(), kSid, 0.1, 1318);
  std::size_t n = 0;
  for (const auto& v : d.views) n += v.points.size();
  const std::clock_t c0 = std::clock();
  const InitResult res = initialize(d, kSid);
  const double cpu_s = double(std::clock() - c0) / CLOCKS_PER_SEC;
  std::printf("initialize: CPU %.3f s; ", cpu_s);
  std::printf(
      "initialize: %zu views, %zu points (%.0f per view): Zhang %.3f s (%d iterations), "
      "total %.3f s\n",
      d.views.size(), n, double(n) / d.views.size(), res.seconds_zhang, res.zhang_iterations,
      res.seconds_total);
  EXPECT_GT(res.seconds_total, 0.0);
  EXPECT_LE(res.seconds_zhang, res.seconds_total);
}

}  // namespace
}  // namespace carm::fit
