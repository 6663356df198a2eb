// The reprojection residual (22) of fitter/calib: "values are right" against the Eigen
// reference chain of fitter/model, and "gradients are consistent" against central finite
// differences, for every parametrisation calibrate() uses.
#include "calib/chain_problem.hpp"
#include "solve/block_lm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace carm::fit {
namespace {

// A non-ideal chain with all parameters away from special values.
ChainState odd_state() {
  ChainState s;
  s.kin.E0_R = exp_so3(Vec3(0.2, -0.1, 0.3));
  s.kin.E0_t = Vec3(10, -20, -700);
  s.kin.r = 760;
  s.kin.a = Vec3(0.02, 0.999, -0.03).normalized();
  s.kin.p = Vec3(3, 0, 755);
  s.kin.Eac = exp_so3(Vec3(0.01, -0.02, 1.5));
  s.f = 2500;
  s.k = 2.5;
  s.delta = 4.5;
  return s;
}

ChainData board_views(int deg_u, int deg_v) {
  ChainData d;
  AnglePoly fu, fv;
  fu.degree = deg_u;
  fv.degree = deg_v;
  const double views[4][3] = {{0, 0, 1000}, {20, -10, 1000}, {-30, 30, 1100}, {10, 45, 900}};
  for (const auto& a : views) {
    ChainView v;
    v.alpha_deg = a[0];
    v.beta_deg = a[1];
    v.sid_mm = a[2];
    v.begin = static_cast<int>(d.X.size());
    for (int i = -3; i <= 3; ++i)
      for (int j = -3; j <= 3; ++j) {
        d.X.emplace_back(20.0 * i, 20.0 * j, 3.0 * i * j / 9.0);
        d.uv.emplace_back(500 + i, 510 - j);
        d.point_id.push_back(static_cast<int>(d.X.size()));
      }
    v.end = static_cast<int>(d.X.size());
    v.basis_u = fu.basis(v.alpha_deg, v.beta_deg);
    v.basis_v = fv.basis(v.alpha_deg, v.beta_deg);
    d.views.push_back(v);
  }
  return d;
}

// The chain places the board in front of the source (world origin ~ 700 mm ahead).
void expect_in_front(const ChainProblem& p, const ChainData& d) {
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const Mat4 T = T_w_cam(p.state().kin, d.views[j].alpha_deg, d.views[j].beta_deg);
    const Vec3 Xc = T.inverse().topLeftCorner<3, 4>() * Eigen::Vector4d(0, 0, 0, 1);
    ASSERT_GT(Xc.z(), 100.0) << "test set-up: view " << j << " looks away from the board";
  }
}

class Collect final : public solve::ResidualSink {
 public:
  void add(int, int, const double* r, const double*, const double*) override {
    res.emplace_back(r[0], r[1]);
  }
  std::vector<Eigen::Vector2d> res;
};

TEST(ChainValues, ResidualsMatchReferenceProjection) {
  ChainData d = board_views(2, 1);
  ChainConfig cfg;
  cfg.focal = FocalKind::LinearSid;
  cfg.pp_per_view = false;
  cfg.deg_u = 2;
  cfg.deg_v = 1;
  ChainState s = odd_state();
  s.cu = {512, 3, -2, 0.5, 0.25, -0.75};
  s.cv = {500, -1, 2};
  ChainProblem p(&d, cfg, s);
  expect_in_front(p, d);
  Collect c;
  p.evaluate(false, c);
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const ChainView& v = d.views[j];
    const Mat4 T = T_w_cam(s.kin, v.alpha_deg, v.beta_deg);
    const Mat3 R = T.topLeftCorner<3, 3>().transpose();
    const Vec3 t = -R * T.topRightCorner<3, 1>();
    AnglePoly pu, pv;
    pu.degree = 2;
    pu.coef = s.cu;
    pv.degree = 1;
    pv.coef = s.cv;
    const double f = s.k * (v.sid_mm + s.delta);
    Mat3 K;
    K << f, 0, pu.eval(v.alpha_deg, v.beta_deg), 0, f, pv.eval(v.alpha_deg, v.beta_deg), 0, 0, 1;
    Mat34 P;
    P.leftCols<3>() = K * R;
    P.col(3) = K * t;
    for (int i = v.begin; i < v.end; ++i) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(project(P, d.X[i], &uv));
      EXPECT_NEAR(c.res[i].x(), uv.x() - d.uv[i].x(), 1e-8);
      EXPECT_NEAR(c.res[i].y(), uv.y() - d.uv[i].y(), 1e-8);
    }
  }
}

// Tolerance: central differences with h = 1e-6 leave O(h^2 * third derivative) plus
// rounding O(eps |r| / h) ~ 1e-16 * 1e3 / 1e-6 = 1e-7 relative; 1e-5 leaves margin and
// still catches any wrong term (a wrong sign or factor gives O(1)).
constexpr double kFdTol = 1e-5;

TEST(ChainGradients, M1PerViewPrincipalPoint) {
  ChainData d = board_views(0, 0);
  ChainConfig cfg;
  ChainState s = odd_state();
  s.pp.assign(d.views.size(), Eigen::Vector2d(510, 505));
  ChainProblem p(&d, cfg, s);
  const auto c = solve::check_jacobian(p);
  const auto names = p.names();
  for (std::size_t k = 0; k < c.global_rel_err.size(); ++k)
    EXPECT_LT(c.global_rel_err[k], kFdTol) << names[k];
  for (double e : c.local_rel_err) EXPECT_LT(e, kFdTol);
}

TEST(ChainGradients, M3LinearFocalAndPolynomials) {
  ChainData d = board_views(3, 2);
  ChainConfig cfg;
  cfg.focal = FocalKind::LinearSid;
  cfg.pp_per_view = false;
  cfg.deg_u = 3;
  cfg.deg_v = 2;
  ChainState s = odd_state();
  s.cu.assign(10, 1.0);
  s.cu[0] = 512;
  s.cv.assign(6, -0.5);
  s.cv[0] = 500;
  ChainProblem p(&d, cfg, s);
  const auto c = solve::check_jacobian(p);
  const auto names = p.names();
  for (std::size_t k = 0; k < c.global_rel_err.size(); ++k)
    EXPECT_LT(c.global_rel_err[k], kFdTol) << names[k];
}

TEST(ChainGradients, DumayAxisThroughO) {
  ChainData d = board_views(0, 0);
  ChainConfig cfg;
  cfg.pp_per_view = false;
  cfg.tie_p_to_r = true;
  ChainState s = odd_state();
  s.cu = {512};
  s.cv = {500};
  ChainProblem p(&d, cfg, s);
  const auto c = solve::check_jacobian(p);
  const auto names = p.names();
  for (std::size_t k = 0; k < c.global_rel_err.size(); ++k)
    EXPECT_LT(c.global_rel_err[k], kFdTol) << names[k];
}

TEST(ChainGradients, AxisNearCoordinateAxesAndSmallAngles) {
  // The tangent basis switches its helper axis with a's smallest component; the alpha
  // rotation goes through the small-angle branch of the right Jacobian at alpha ~ 0.
  ChainData d = board_views(0, 0);
  d.views[1].alpha_deg = 1e-7;
  ChainConfig cfg;
  for (const Vec3& a : {Vec3(0, 1, 0), Vec3(0.7, 0.7, 0.1).normalized(), Vec3(0, 0.1, 1).normalized()}) {
    ChainState s = odd_state();
    s.kin.a = a;
    s.pp.assign(d.views.size(), Eigen::Vector2d(510, 505));
    ChainProblem p(&d, cfg, s);
    const auto c = solve::check_jacobian(p);
    EXPECT_LT(c.max_rel_err, kFdTol) << a.transpose();
  }
}

// A flex configuration with every channel present: the gravity basis of order 2 (or a
// polynomial of degree 2) and coefficients of a real gantry's size.
void add_flex(FlexBasisKind kind, ChainConfig* cfg, ChainState* s) {
  cfg->flex_basis.kind = kind;
  cfg->flex_basis.order = 2;
  cfg->flex_basis.gravity_ref = Vec3(0.01, -0.02, 1).normalized();
  cfg->flex_basis.gravity_axis = s->kin.a;
  const int nb = cfg->flex_basis.term_count();
  const double size[kFlexChannels] = {2e-3, -1.5e-3, 1e-3, 1.5, -2.0, 3.0, 1e-2, 3e-3, 2.0};
  for (int c = 0; c < kFlexChannels; ++c) {
    cfg->flex_terms[c] = nb;
    cfg->flex_prior_scale[c] = 10 * std::fabs(size[c]);
    s->flex[c].resize(nb);
    for (int t = 0; t < nb; ++t) s->flex[c][t] = size[c] * (t % 2 ? -0.5 : 1.0) / (1 + t);
  }
}

// The flex residuals equal reference_eval's projection of the same model (fitter/model):
// the problem and the evaluation the blob records agree term by term.
TEST(ChainValues, FlexResidualsMatchReferenceEval) {
  for (const FlexBasisKind kind : {FlexBasisKind::Gravity, FlexBasisKind::Poly}) {
    ChainData d = board_views(1, 1);
    ChainConfig cfg;
    cfg.focal = FocalKind::LinearSid;
    cfg.pp_per_view = false;
    cfg.deg_u = 1;
    cfg.deg_v = 1;
    ChainState s = odd_state();
    s.cu = {512, 3, -2};
    s.cv = {500, -1, 2};
    add_flex(kind, &cfg, &s);
    ChainProblem p(&d, cfg, s);
    Model m;
    m.kind = ModelKind::Flex;
    m.kin = s.kin;
    m.focal_kind = FocalKind::LinearSid;
    m.k_px_per_mm = s.k;
    m.delta_mm = s.delta;
    m.u0_poly.degree = 1;
    m.u0_poly.coef = s.cu;
    m.v0_poly.degree = 1;
    m.v0_poly.coef = s.cv;
    m.flex.basis = cfg.flex_basis;
    m.flex.coef = s.flex;
    Collect c;
    p.evaluate(false, c);
    for (std::size_t j = 0; j < d.views.size(); ++j) {
      const ChainView& v = d.views[j];
      Pose pose;
      ASSERT_EQ(reference_eval(m, v.alpha_deg, v.beta_deg, v.sid_mm, &pose), EvalStatus::Ok);
      EXPECT_GT(std::fabs(pose.K(0, 1)), 0.1) << "test set-up: the skew must not vanish";
      for (int i = v.begin; i < v.end; ++i) {
        Eigen::Vector2d uv;
        ASSERT_TRUE(project(pose.P, d.X[i], &uv));
        EXPECT_NEAR(c.res[i].x(), uv.x() - d.uv[i].x(), 1e-8);
        EXPECT_NEAR(c.res[i].y(), uv.y() - d.uv[i].y(), 1e-8);
      }
    }
  }
}

// Without flex terms the flex code path is off and the residuals are the chain's.
TEST(ChainValues, FlexWithZeroCoefficientsIsTheChain) {
  ChainData d = board_views(0, 0);
  ChainConfig cfg;
  ChainState s = odd_state();
  s.pp.assign(d.views.size(), Eigen::Vector2d(510, 505));
  ChainProblem rigid(&d, cfg, s);
  add_flex(FlexBasisKind::Gravity, &cfg, &s);
  for (auto& ch : s.flex) std::fill(ch.begin(), ch.end(), 0.0);
  ChainProblem flex(&d, cfg, s);
  Collect a, b;
  rigid.evaluate(false, a);
  flex.evaluate(false, b);
  ASSERT_EQ(a.res.size(), b.res.size());
  for (std::size_t i = 0; i < a.res.size(); ++i) EXPECT_LT((a.res[i] - b.res[i]).norm(), 1e-9);
}

TEST(ChainGradients, FlexEveryChannelBothBases) {
  for (const FlexBasisKind kind : {FlexBasisKind::Gravity, FlexBasisKind::Poly}) {
    for (const FocalKind focal : {FocalKind::Fixed, FocalKind::LinearSid}) {
      ChainData d = board_views(1, 2);
      ChainConfig cfg;
      cfg.focal = focal;
      cfg.pp_per_view = false;
      cfg.deg_u = 1;
      cfg.deg_v = 2;
      ChainState s = odd_state();
      s.cu = {512, 3, -2};
      s.cv = {500, -1, 2, 0.5, 0.1, -0.2};
      add_flex(kind, &cfg, &s);
      ChainProblem p(&d, cfg, s);
      const auto c = solve::check_jacobian(p);
      const auto names = p.names();
      for (std::size_t k = 0; k < c.global_rel_err.size(); ++k)
        EXPECT_LT(c.global_rel_err[k], kFdTol) << names[k];
    }
  }
}

// The prior: one residual per flex coefficient, coefficient / scale, Jacobian 1 / scale.
TEST(ChainPrior, OneResidualPerFlexCoefficient) {
  ChainData d = board_views(0, 0);
  ChainConfig cfg;
  cfg.pp_per_view = false;
  ChainState s = odd_state();
  s.cu = {512};
  s.cv = {500};
  add_flex(FlexBasisKind::Gravity, &cfg, &s);
  ChainProblem p(&d, cfg, s);
  ASSERT_EQ(p.prior_count(), kFlexChannels * 9);
  std::vector<double> r(p.prior_count()), J(static_cast<std::size_t>(p.prior_count()) * p.global_dim(), 0.0);
  p.prior(r.data(), J.data());
  const auto [off, n] = p.block("flex.skew");
  ASSERT_EQ(n, 9);
  const int k = kFlexSkew * 9 + 3;  // the skew channel's 4th term
  EXPECT_NEAR(r[k], s.flex[kFlexSkew][3] / cfg.flex_prior_scale[kFlexSkew], 1e-15);
  EXPECT_NEAR(J[static_cast<std::size_t>(k) * p.global_dim() + off + 3],
              1.0 / cfg.flex_prior_scale[kFlexSkew], 1e-15);
}

TEST(ChainGradients, RightJacobianOfExp) {
  // so3_right_jacobian: Exp(phi + d) ~ Exp(phi) Exp(Jr d).
  const Vec3 phi(0.3, -0.4, 0.5), d(1e-6, -2e-6, 1.5e-6);
  const Mat3 lhs = exp_so3(phi + d);
  const Mat3 rhs = exp_so3(phi) * exp_so3(so3_right_jacobian(phi) * d);
  EXPECT_LT((lhs - rhs).norm(), 1e-11);
}

}  // namespace
}  // namespace carm::fit
