// estimate_focal_law() against the known k, delta of the in-test plate series.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "init/initialize.hpp"
#include "synth.hpp"

namespace carm::fit {
namespace {

constexpr double kK = 2.5, kDelta = 7.0, kGap = 12.0;
const std::vector<double> kSids = {900, 940, 980, 1020, 1060, 1100, 1150, 1200};

// A plate on a spacer well in front of the detector: delta is determined.
TEST(FocalLaw, RecoversKAndDeltaWithASpacer) {
  constexpr double kSpacerGap = 150.0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Dataset d = test::synth_plate_series(kK, kDelta, kSpacerGap, kSids, 0.1, seed);
    const FocalLaw law = estimate_focal_law(d);
    EXPECT_EQ(law.n_sids, 8);
    ASSERT_EQ(law.views.size(), kSids.size());
    std::printf("spacer gap %.0f mm: k %.6f (sigma %.2g), delta %.3f mm (sigma %.3f), eps %.3f\n",
                kSpacerGap, law.k_px_per_mm, law.sigma_k, law.delta_mm, law.sigma_delta_mm,
                law.eps_mm);
    // At 0.1 px and 8 SIDs over 900-1200 mm, sigma_delta is about 4 mm (information only
    // from the curvature of 1 / (sid + eps)): the bound is 4 sigma, and 15 mm absolute.
    EXPECT_NEAR(law.k_px_per_mm, kK, 2e-3 * kK);
    EXPECT_NEAR(law.delta_mm, kDelta, 15.0);
    EXPECT_NEAR(law.eps_mm, kDelta - kSpacerGap, 15.0);
    // The sigmas are honest: the truth lies within 4 of them.
    EXPECT_GT(law.sigma_delta_mm, 0.0);
    EXPECT_LT(std::fabs(law.delta_mm - kDelta), 4 * law.sigma_delta_mm);
    EXPECT_LT(std::fabs(law.k_px_per_mm - kK), 4 * law.sigma_k);
    for (const FocalLawView& v : law.views) EXPECT_LT(v.fit_rms_px, 0.2);
  }
}

// The plate flat against the detector (gap 12 mm): m = k (1 + g / (sid + eps)) barely
// varies, so delta and eps are poorly determined; k stays good and the sigmas and the
// note say how bad delta is.
TEST(FocalLaw, SmallGapGivesKAndAnHonestDeltaSigma) {
  int covered = 0;
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Dataset d = test::synth_plate_series(kK, kDelta, kGap, kSids, 0.1, seed);
    const FocalLaw law = estimate_focal_law(d);
    std::printf("gap %.0f mm: k %.6f (sigma %.2g), delta %.2f mm (sigma %.2f)\n", kGap,
                law.k_px_per_mm, law.sigma_k, law.delta_mm, law.sigma_delta_mm);
    EXPECT_NEAR(law.k_px_per_mm, kK, 5e-3 * kK);
    if (std::fabs(law.delta_mm - kDelta) < 3 * law.sigma_delta_mm) ++covered;
    if (law.sigma_delta_mm > 2.0) {
      EXPECT_FALSE(law.notes.empty());
    }
  }
  EXPECT_GE(covered, 5);  // 3-sigma coverage: at most one miss in six
}

// delta from a focal length fitted at one SID and the plate's k: well conditioned even with
// the plate flat on the detector.
TEST(FocalLaw, DeltaFromACalibratedFocalLength) {
  const Dataset d = test::synth_plate_series(kK, kDelta, kGap, kSids, 0.1, 8);
  const FocalLaw law = estimate_focal_law(d);
  const double f_cal = kK * (1200.0 + kDelta);  // what M1 fits at SID 1200
  double sigma = 0;
  const double delta = delta_from_focal(law, f_cal, 1200.0, &sigma);
  std::printf("delta from f: %.3f mm (sigma %.3f), from (31): %.2f mm (sigma %.2f)\n", delta, sigma,
              law.delta_mm, law.sigma_delta_mm);
  EXPECT_LT(sigma, law.sigma_delta_mm);
  EXPECT_NEAR(delta, kDelta, 4 * sigma);
  EXPECT_NEAR(delta, kDelta, 5.0);
}

TEST(FocalLaw, ExactDataGiveExactLaw) {
  const Dataset d = test::synth_plate_series(kK, kDelta, kGap, kSids, 0.0, 4);
  const FocalLaw law = estimate_focal_law(d);
  EXPECT_NEAR(law.k_px_per_mm, kK, 1e-7);
  EXPECT_NEAR(law.delta_mm, kDelta, 1e-3);
  EXPECT_NEAR(law.eps_mm, kDelta - kGap, 1e-3);
  EXPECT_LT(law.rms_residual_px, 1e-6);
}

TEST(FocalLaw, ThreeSidsAreEnoughTwoAreNot) {
  const Dataset d3 = test::synth_plate_series(kK, kDelta, kGap, {900, 1050, 1200}, 0.0, 5);
  const FocalLaw law = estimate_focal_law(d3);
  EXPECT_NEAR(law.delta_mm, kDelta, 1e-2);
  EXPECT_EQ(law.sigma_delta_mm, 0.0);  // no degrees of freedom left
  const Dataset d2 = test::synth_plate_series(kK, kDelta, kGap, {900, 1200, 1200, 900}, 0.1, 6);
  EXPECT_THROW(estimate_focal_law(d2), InitError);
}

TEST(FocalLaw, MotionViewsAreIgnored) {
  Dataset d = test::synth_plate_series(kK, kDelta, kGap, kSids, 0.0, 7);
  d.views[0].setup = Setup::Motion;  // no longer part of the plate series
  d.views[0].sid_mm = 5000;          // would wreck the fit if it were used
  EXPECT_NEAR(estimate_focal_law(d).k_px_per_mm, kK, 1e-7);
  EXPECT_EQ(estimate_focal_law(d).views.size(), kSids.size() - 1);
}

}  // namespace
}  // namespace carm::fit
