// The report's projection uncertainty (FitResult::uncertainty, from the parameter
// covariance) against Monte-Carlo refits, as mrcal validates its own: the same simulated
// C-arm is imaged again and again with fresh pixel noise, each dataset is refitted, and
// the spread of the refitted models' projections must match the predicted sigma.
#include "calib/calibrate.hpp"
#include "sim/sim.hpp"
#include "truth/truth.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace carm::fit {
namespace {

// Every third crossing of the paper's board (9 x 9 at 30 mm): the same geometry at a
// tenth of the cost, so that 200 refits take seconds.
std::map<int, Vec3> sparse_board() {
  std::map<int, Vec3> b;
  for (const auto& [id, X] : paper_board())
    if ((id / 27) % 3 == 1 && (id % 27) % 3 == 1) b[id] = X;
  return b;
}

struct Spread {
  double predicted_rms_px = 0;  // mean over refits of the reported 1-sigma rms
  double observed_rms_px = 0;   // sqrt(mean over lattice points of the refits' variance)
};

class ProjectionUncertainty : public ::testing::TestWithParam<ModelKind> {};

// M2: global parameters only. M1: a principal point per view, so the local and cross
// blocks of the covariance enter (the nearest view's, as the runtime evaluates M1).
TEST_P(ProjectionUncertainty, MatchesMonteCarloRefits) {
  // The default C-arm without its principal-point sag: the sag's sines are not exactly
  // polynomials, and a model that cannot follow the truth inflates the residual variance
  // (by ~7 % here) without adding to the spread. This test is about the covariance alone.
  SimCarm carm = default_carm();
  for (int i = 0; i < 4; ++i) carm.sag.su[i] = carm.sag.sv[i] = 0;
  SimOptions so;
  so.phantom = sparse_board();
  so.noise_px = 0.3;
  FitOptions fo;
  fo.kind = GetParam();
  fo.deg_u = 2;  // M2 at fixed degrees: cross-validation would change the model between refits
  fo.deg_v = 2;
  fo.huber_px = 0;        // plain least squares: the covariance's own assumption
  fo.reject_sigmas = 1e9;  // no rejection, so every refit sees the same points

  std::vector<Ray> rays;
  for (const Orientation& o : so.orientations) rays.push_back(central_ray(carm.P(o.alpha_deg, o.beta_deg, 1000)));
  const std::vector<Vec3> lattice = lattice_around(rays_centre(rays), 100.0, 5);

  const int n_refits = 200;
  std::vector<UncertaintyRow> grid;
  std::vector<Spread> spread;
  // sums[row][point]: sum and sum of squares of u and v over the refits
  std::vector<std::vector<Eigen::Vector2d>> sum, sum2;
  for (int k = 0; k < n_refits; ++k) {
    so.seed = 1000 + k;
    const FitResult r = calibrate(simulate(carm, so), fo);
    if (k == 0) {
      grid = r.uncertainty;
      ASSERT_EQ(grid.size(), 25u);
      spread.assign(grid.size(), {});
      sum.assign(grid.size(), std::vector<Eigen::Vector2d>(lattice.size(), Eigen::Vector2d::Zero()));
      sum2 = sum;
    }
    ASSERT_EQ(r.uncertainty.size(), grid.size());
    for (std::size_t g = 0; g < grid.size(); ++g) {
      spread[g].predicted_rms_px += r.uncertainty[g].rms_px / n_refits;
      Pose pose;
      ASSERT_EQ(reference_eval(r.model, grid[g].alpha_deg, grid[g].beta_deg, grid[g].sid_mm, &pose),
                EvalStatus::Ok);
      for (std::size_t i = 0; i < lattice.size(); ++i) {
        Eigen::Vector2d uv;
        ASSERT_TRUE(project(pose.P, lattice[i], &uv));
        sum[g][i] += uv;
        sum2[g][i] += uv.cwiseProduct(uv);
      }
    }
  }
  double worst = 0, pooled_pred = 0, pooled_obs = 0;
  for (std::size_t g = 0; g < grid.size(); ++g) {
    double var = 0;
    for (std::size_t i = 0; i < lattice.size(); ++i) {
      const Eigen::Vector2d mean = sum[g][i] / n_refits;
      const Eigen::Vector2d v = (sum2[g][i] - n_refits * mean.cwiseProduct(mean)) / (n_refits - 1);
      var += v.sum();
    }
    spread[g].observed_rms_px = std::sqrt(var / lattice.size());
    const double ratio = spread[g].predicted_rms_px / spread[g].observed_rms_px;
    std::printf("alpha %6.1f beta %6.1f %s: predicted %.4f px, refits %.4f px, ratio %.3f\n",
                grid[g].alpha_deg, grid[g].beta_deg, grid[g].inside_domain ? "inside " : "outside",
                spread[g].predicted_rms_px, spread[g].observed_rms_px, ratio);
    worst = std::max(worst, std::fabs(ratio - 1));
    pooled_pred += spread[g].predicted_rms_px * spread[g].predicted_rms_px;
    pooled_obs += spread[g].observed_rms_px * spread[g].observed_rms_px;
  }
  const double pooled = std::sqrt(pooled_pred / pooled_obs);
  std::printf("pooled ratio %.3f, worst row %.3f off\n", pooled, worst);
  // 200 refits estimate a standard deviation to ~5 % (1 / sqrt(2 n)), and the 25 rows are
  // strongly correlated: each row within 10 %, the pooled figure within 5 %.
  EXPECT_NEAR(pooled, 1.0, 0.05);
  EXPECT_LE(worst, 0.10);
}

INSTANTIATE_TEST_SUITE_P(Kinds, ProjectionUncertainty,
                         ::testing::Values(ModelKind::M1, ModelKind::M2),
                         [](const auto& info) { return std::string(model_kind_name(info.param)); });

}  // namespace
}  // namespace carm::fit
