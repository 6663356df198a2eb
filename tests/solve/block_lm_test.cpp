// The engine against a toy problem whose solution and Jacobian we know in closed form:
// points on circles, one circle per group. Global: radius R and phase phi; local: the
// circle's centre (cx, cy). Residual of point i at known angle t_i:
//   (cx + R cos(t_i + phi) - x_i, cy + R sin(t_i + phi) - y_i).
#include "solve/block_lm.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <random>

namespace {

using carm::fit::solve::BlockProblem;
using carm::fit::solve::ResidualSink;

class Circles final : public BlockProblem {
 public:
  struct Pt {
    int group;
    double t, x, y;
  };
  std::vector<Pt> pts;
  int groups = 0;
  double R = 1, phi = 0;
  std::vector<Eigen::Vector2d> c;
  bool wrong_jacobian = false;  // for the must-fail check of the FD checker

  int global_dim() const override { return 2; }
  int group_count() const override { return groups; }
  int local_dim() const override { return 2; }
  int point_count() const override { return static_cast<int>(pts.size()); }
  void evaluate(bool jac, ResidualSink& sink) const override {
    for (int i = 0; i < point_count(); ++i) {
      const Pt& p = pts[i];
      const double a = p.t + phi;
      const double r[2] = {c[p.group].x() + R * std::cos(a) - p.x,
                           c[p.group].y() + R * std::sin(a) - p.y};
      const double G[4] = {std::cos(a), -R * std::sin(a) * (wrong_jacobian ? 1.01 : 1.0),
                           std::sin(a), R * std::cos(a)};
      const double L[4] = {1, 0, 0, 1};
      sink.add(i, p.group, r, jac ? G : nullptr, jac ? L : nullptr);
    }
  }
  void plus(const double* dg, const double* dl) override {
    R += dg[0];
    phi += dg[1];
    for (int j = 0; j < groups; ++j) c[j] += Eigen::Vector2d(dl[2 * j], dl[2 * j + 1]);
  }
  void save() override { saved_ = {R, phi, c}; }
  void restore() override {
    R = saved_.R;
    phi = saved_.phi;
    c = saved_.c;
  }

 private:
  struct S {
    double R, phi;
    std::vector<Eigen::Vector2d> c;
  } saved_{};
};

constexpr double kTrueR = 3.0, kTruePhi = 0.3;

Circles make(int groups, int per, double noise, unsigned seed, double outlier_frac = 0) {
  Circles p;
  p.groups = groups;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector2d> truth;
  for (int j = 0; j < groups; ++j) truth.emplace_back(2.0 * j, -1.0 * j);
  for (int j = 0; j < groups; ++j)
    for (int i = 0; i < per; ++i) {
      const double t = 0.7 * i;
      double x = truth[j].x() + kTrueR * std::cos(t + kTruePhi) + n(rng);
      double y = truth[j].y() + kTrueR * std::sin(t + kTruePhi) + n(rng);
      if (u(rng) < outlier_frac) x += 5.0;
      p.pts.push_back({j, t, x, y});
    }
  p.c = truth;
  for (auto& c : p.c) c += Eigen::Vector2d(0.4, -0.3);
  p.R = 2.5;
  p.phi = 0.1;
  return p;
}

TEST(BlockLm, ValuesConvergeToTruthWithoutNoise) {
  Circles p = make(5, 12, 0.0, 1);
  carm::fit::solve::SolveOptions o;
  o.huber_px = 0;
  const auto s = carm::fit::solve::solve(p, o);
  EXPECT_TRUE(s.converged) << s.stop_reason;
  EXPECT_NEAR(p.R, kTrueR, 1e-9);
  EXPECT_NEAR(p.phi, kTruePhi, 1e-9);
  EXPECT_NEAR(p.c[3].x(), 6.0, 1e-9);
  EXPECT_LT(s.rms_px, 1e-9);
}

TEST(BlockLm, CovarianceMatchesDenseInverse) {
  Circles p = make(4, 10, 0.05, 2);
  carm::fit::solve::SolveOptions o;
  o.huber_px = 0;
  carm::fit::solve::solve(p, o);
  // Dense J at the solution, built independently from the closed form.
  const int n = p.point_count(), np = 2 + 2 * p.groups;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(2 * n, np);
  Eigen::VectorXd r(2 * n);
  for (int i = 0; i < n; ++i) {
    const auto& q = p.pts[i];
    const double a = q.t + p.phi;
    J(2 * i, 0) = std::cos(a);
    J(2 * i, 1) = -p.R * std::sin(a);
    J(2 * i + 1, 0) = std::sin(a);
    J(2 * i + 1, 1) = p.R * std::cos(a);
    J(2 * i, 2 + 2 * q.group) = 1;
    J(2 * i + 1, 3 + 2 * q.group) = 1;
    r(2 * i) = p.c[q.group].x() + p.R * std::cos(a) - q.x;
    r(2 * i + 1) = p.c[q.group].y() + p.R * std::sin(a) - q.y;
  }
  // At the minimum the gradient vanishes.
  EXPECT_LT((J.transpose() * r).norm(), 1e-8);
  const double s2 = r.squaredNorm() / (2 * n - np);
  const Eigen::MatrixXd C = (J.transpose() * J).inverse() * s2;
  const auto cov = carm::fit::solve::covariance(p, o);
  ASSERT_TRUE(cov.ok);
  EXPECT_NEAR(cov.sigma2, s2, 1e-12);
  EXPECT_NEAR(cov.global(0, 0), C(0, 0), 1e-10 * C(0, 0) + 1e-14);
  EXPECT_NEAR(cov.global(0, 1), C(0, 1), 1e-9 * std::abs(C(0, 0)) + 1e-14);
  EXPECT_NEAR(cov.local[2](1, 1), C(7, 7), 1e-9 * C(7, 7));
  EXPECT_NEAR(cov.cross[1](1, 0), C(1, 4), 1e-9 * std::sqrt(C(1, 1) * C(4, 4)));
}

TEST(BlockLm, FixedParameterStaysPut) {
  Circles p = make(3, 10, 0.0, 3);
  carm::fit::solve::SolveOptions o;
  o.global_fixed = {true, false};  // R held at its wrong start 2.5
  carm::fit::solve::solve(p, o);
  EXPECT_EQ(p.R, 2.5);
  EXPECT_GT(std::abs(p.phi - 0.1), 1e-3);  // phi moved
}

TEST(BlockLm, HuberResistsOutliersBetterThanPlainLeastSquares) {
  Circles a = make(6, 20, 0.01, 4, 0.08), b = a;
  carm::fit::solve::SolveOptions huber, plain;
  huber.huber_px = 0.05;
  plain.huber_px = 0;
  carm::fit::solve::solve(a, huber);
  carm::fit::solve::solve(b, plain);
  EXPECT_LT(std::abs(a.R - kTrueR), 0.5 * std::abs(b.R - kTrueR));
}

TEST(BlockLm, GradientCheckerAcceptsRightJacobian) {
  Circles p = make(3, 8, 0.01, 5);
  const auto c = carm::fit::solve::check_jacobian(p);
  EXPECT_LT(c.max_rel_err, 1e-7);
}

TEST(BlockLm, GradientCheckerRejectsWrongJacobian) {
  Circles p = make(3, 8, 0.01, 5);
  p.wrong_jacobian = true;
  const auto c = carm::fit::solve::check_jacobian(p);
  EXPECT_GT(c.global_rel_err[1], 1e-3);
  EXPECT_LT(c.global_rel_err[0], 1e-7);
}

}  // namespace
