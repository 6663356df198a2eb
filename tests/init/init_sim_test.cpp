// initialize() and estimate_focal_law() against the simulator's truth (tools/sim): an
// independent implementation of the chain, a principal point that sags with the
// orientation (Zhang's constant pp only approximates it), the paper's 56-view grid.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "init/initialize.hpp"
#include "sim/sim.hpp"

namespace carm::fit {
namespace {

constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;

double angle_deg(const Mat3& A, const Mat3& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle() * kDegPerRad;
}
double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDegPerRad;
}

// The brief's bounds at 0.1 px, although the sagging principal point (several px) biases
// the constant-intrinsics start; p gets 5 mm (measured: up to 2.3 mm).
constexpr double kRTolRel = 0.01, kEacTolDeg = 0.2, kAxisTolDeg = 0.2, kPTolMm = 5.0,
                 kFTolRel = 0.005;

void check(const SimCarm& carm, std::uint64_t noise_seed, double outliers = 0.0) {
  SimOptions so;
  so.seed = noise_seed;
  so.outlier_fraction = outliers;
  so.drop_fraction = outliers > 0 ? 0.1 : 0.0;
  so.sids = {1000.0};
  SimTruth truth;
  const Dataset d = simulate(carm, so, &truth);
  const InitResult res = initialize(d, 1000.0);
  const Kinematics &k = res.kin, &t = carm.kin;
  std::printf(
      "%s seed %llu: r %.2f/%.2f, Eac %.3f deg, a %.3f deg, p %.2f mm, f %.2f/%.2f, "
      "zhang rms %.3f px\n",
      carm.name.c_str(), (unsigned long long)carm.seed, k.r, t.r, angle_deg(k.Eac, t.Eac),
      angle_deg(k.a, t.a), (k.p - t.p).norm(), res.f_px, carm.f(1000.0), res.zhang_rms_px);
  EXPECT_LT(std::fabs(k.r - t.r) / t.r, kRTolRel);
  EXPECT_LT(angle_deg(k.Eac, t.Eac), kEacTolDeg);
  EXPECT_LT(angle_deg(k.a, t.a), kAxisTolDeg);
  EXPECT_LT((k.p - t.p).norm(), kPTolMm);
  EXPECT_LT(std::fabs(res.f_px - carm.f(1000.0)) / carm.f(1000.0), kFTolRel);
  EXPECT_FALSE(res.r_held);
  EXPECT_FALSE(res.axis_held);
}

TEST(InitializeSim, DefaultCarm) {
  check(default_carm(false), 1);
}
TEST(InitializeSim, DefaultCarmRolled90) {
  check(default_carm(true), 2);
}

TEST(InitializeSim, RandomCarms) {
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    check(random_carm(seed), seed);
  }
}

TEST(InitializeSim, RandomCarmsRolledAndNegativeSense) {
  RandomCarmOptions o;
  o.roll90 = true;
  o.flip_alpha_sense = true;
  for (std::uint64_t seed : {21u, 22u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SimCarm c = random_carm(seed, o);
    ASSERT_LT(c.kin.a.y(), 0.0);
    check(c, seed);
  }
}

TEST(InitializeSim, OutliersAndDroppedPoints) {
  check(random_carm(31), 31, /*outliers=*/0.02);
}

TEST(FocalLawSim, PlateSeriesGivesK) {
  const SimCarm carm = default_carm(false);
  SimOptions so;
  so.seed = 3;
  so.plate_series = true;
  const Dataset d = simulate(carm, so);
  const FocalLaw law = estimate_focal_law(d);
  std::printf(
      "sim plate series: k %.6f (truth %.6f, sigma %.2g), delta %.2f (truth %.2f, "
      "sigma %.2f), eps %.2f (truth %.2f)\n",
      law.k_px_per_mm, carm.k_px_per_mm(), law.sigma_k, law.delta_mm, carm.delta_mm,
      law.sigma_delta_mm, law.eps_mm, carm.plate_eps_mm());
  EXPECT_EQ(law.n_sids, 6);
  EXPECT_NEAR(law.k_px_per_mm, carm.k_px_per_mm(), 2e-3 * carm.k_px_per_mm());
  EXPECT_LT(std::fabs(law.k_px_per_mm - carm.k_px_per_mm()), 4 * law.sigma_k);
  EXPECT_LT(std::fabs(law.delta_mm - carm.delta_mm), 4 * law.sigma_delta_mm);
  // delta from the focal length at one SID (here the truth's) and the plate's k.
  double sigma = 0;
  const double delta = delta_from_focal(law, carm.f(1000.0), 1000.0, &sigma);
  EXPECT_NEAR(delta, carm.delta_mm, std::max(4 * sigma, 0.5));
}

}  // namespace
}  // namespace carm::fit
