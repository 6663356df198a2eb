// The model module (fitter/model): reference_eval against docs/blob-format.md section 5
// written out again here from the page, with Eigen's AngleAxis for Rodrigues and explicit
// matrices for MODEL.md (8) (not the module's ealpha / ebeta / geometry helpers), for every
// model kind, and the edges the page states (SID not calibrated, nearest view and its tie,
// the flags, non-finite queries).
#include "model/model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace carm::fit {
namespace {

constexpr double kRad = 3.14159265358979323846 / 180.0;  // written here: independent of geometry

Eigen::Matrix3d rodrigues(const Eigen::Vector3d& w) {
  const double th = w.norm();
  if (th == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(th, w / th).toRotationMatrix();
}

Eigen::Matrix4d rigid(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

// Section 5, step 2: T_w_cam = E0 Ealpha Ebeta [Eac | 0], Ebeta as MODEL.md (8).
Eigen::Matrix4d chain(const Kinematics& k, double alpha_deg, double beta_deg) {
  const Eigen::Matrix3d Ra = rodrigues(alpha_deg * kRad * k.a);
  const double b = beta_deg * kRad, r = k.r;
  Eigen::Matrix4d Eb;
  Eb << 1, 0, 0, 0,                                                //
      0, std::cos(b), -std::sin(b), r * std::sin(b),               //
      0, std::sin(b), std::cos(b), r - r * std::cos(b),            //
      0, 0, 0, 1;
  return rigid(k.E0_R, k.E0_t) * rigid(Ra, k.p - Ra * k.p) * Eb * rigid(k.Eac, Vec3::Zero());
}

// x^(n-m) y^m in order j = n(n+1)/2 + m, x and y the normalised angles (MODEL.md (24)).
double poly(const AnglePoly& p, double alpha_deg, double beta_deg) {
  const double x = (alpha_deg - p.alpha_c) / p.alpha_s, y = (beta_deg - p.beta_c) / p.beta_s;
  double s = 0;
  for (int n = 0, j = 0; n <= p.degree; ++n)
    for (int m = 0; m <= n; ++m, ++j) s += p.coef[j] * std::pow(x, n - m) * std::pow(y, m);
  return s;
}

Kinematics skewed_chain() {
  Kinematics k;
  k.E0_R = rodrigues(Vec3(0.1, -0.2, 0.05));
  k.E0_t = Vec3(12, -30, -790);
  k.r = 780;
  k.a = Vec3(0.02, 0.999, -0.03).normalized();
  k.p = Vec3(3, 0, 805);
  k.Eac = rodrigues(Vec3(0.01, 0.02, 1.5));
  return k;
}

AnglePoly quadratic(double c0) {
  AnglePoly p;
  p.degree = 2;
  p.alpha_c = 5;
  p.alpha_s = 40;
  p.beta_c = -3;
  p.beta_s = 25;
  p.coef = {c0, 1.5, -2.25, 0.75, 0.5, -0.125};
  return p;
}

Model m3() {
  Model m;
  m.kind = ModelKind::M3;
  m.image_width = 1000;
  m.image_height = 800;
  m.pixel_pitch_mm = 0.3;
  m.kin = skewed_chain();
  m.focal_kind = FocalKind::LinearSid;
  m.k_px_per_mm = 3.3;
  m.delta_mm = 7.5;
  m.u0_poly = quadratic(501);
  m.v0_poly = quadratic(398);
  m.domain.alpha_min_deg = -60;
  m.domain.alpha_max_deg = 60;
  m.domain.beta_min_deg = -30;
  m.domain.beta_max_deg = 30;
  m.domain.sid_min_mm = 950;
  m.domain.sid_max_mm = 1200;
  return m;
}

// P, R, t, the source and the detector centre of a pose against the page's, for the
// intrinsics K (fx = K(0,0)).
void expect_pose(const Model& m, const Pose& got, const Eigen::Matrix4d& T, const Mat3& K) {
  const Mat3 R = T.topLeftCorner<3, 3>().transpose();
  const Vec3 c = T.topRightCorner<3, 1>(), t = -R * c;
  Mat34 Rt;
  Rt << R, t;
  const Mat34 P = K * Rt;
  EXPECT_LT((got.K - K).norm(), 1e-9 * K.norm());
  EXPECT_LT((got.R - R).norm(), 1e-12);
  EXPECT_LT((got.t - t).norm(), 1e-9 * (1 + t.norm()));
  EXPECT_LT((got.P - P).norm(), 1e-12 * P.norm());
  EXPECT_LT((got.source_w - c).norm(), 1e-9);
  const double z = K(0, 0) * m.pixel_pitch_mm;
  const Vec3 centre_cam =
      z * K.inverse() * Vec3((m.image_width - 1) / 2.0, (m.image_height - 1) / 2.0, 1);
  EXPECT_LT((got.detector_centre_w - R.transpose() * (centre_cam - t)).norm(), 1e-9);
}

TEST(ReferenceEval, M3IsTheChainWithTheLinearFocalLawAndThePolynomials) {
  const Model m = m3();
  for (double alpha : {-45.0, 0.0, 17.5, 60.0})
    for (double beta : {-30.0, 0.0, 22.0})
      for (double sid : {950.0, 1083.25}) {
        Pose got;
        ASSERT_EQ(reference_eval(m, alpha, beta, sid, &got), EvalStatus::Ok);
        const double f = m.k_px_per_mm * (sid + m.delta_mm);
        Mat3 K;
        K << f, 0, poly(m.u0_poly, alpha, beta), 0, f, poly(m.v0_poly, alpha, beta), 0, 0, 1;
        expect_pose(m, got, chain(m.kin, alpha, beta), K);
        EXPECT_EQ(got.flags, 0u) << alpha << " " << beta << " " << sid;
      }
}

TEST(ReferenceEval, FlagsAndRefusalsAtTheEdges) {
  Model m = m3();
  Pose p;
  EXPECT_EQ(reference_eval(m, 61, 0, 1000, &p), EvalStatus::Ok);
  EXPECT_EQ(p.flags, std::uint32_t(kOutsideDomain));
  EXPECT_EQ(reference_eval(m, 0, -31, 1000, &p), EvalStatus::Ok);
  EXPECT_EQ(p.flags, std::uint32_t(kOutsideDomain));
  EXPECT_EQ(reference_eval(m, 0, 0, 1201, &p), EvalStatus::Ok);
  EXPECT_EQ(p.flags, std::uint32_t(kOutsideDomain));
  // sid + delta <= 0: f <= 0, no real C-arm gets there.
  EXPECT_EQ(reference_eval(m, 0, 0, -m.delta_mm, &p), EvalStatus::SidNotCalibrated);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Pose untouched;
  untouched.flags = 77;
  EXPECT_EQ(reference_eval(m, nan, 0, 1000, &untouched), EvalStatus::BadInput);
  EXPECT_EQ(reference_eval(m, 0, inf, 1000, &untouched), EvalStatus::BadInput);
  EXPECT_EQ(reference_eval(m, 0, 0, nan, &untouched), EvalStatus::BadInput);
  EXPECT_EQ(untouched.flags, 77u);  // `out` is written only on Ok

  // FIXED: only at the calibration SID, within sid_tol_mm.
  m.kind = ModelKind::M2;
  m.focal_kind = FocalKind::Fixed;
  m.f_px = 3400;
  m.sid_cal_mm = 1000;
  EXPECT_EQ(reference_eval(m, 0, 0, 1000 + 0.5, &p), EvalStatus::Ok);
  EXPECT_EQ(p.K(0, 0), 3400);
  EXPECT_EQ(reference_eval(m, 0, 0, 1000 - 0.51, &p), EvalStatus::SidNotCalibrated);
}

TEST(ReferenceEval, M1BorrowsTheNearestViewsPrincipalPointLowestIndexOnATie) {
  Model m = m3();
  m.kind = ModelKind::M1;
  m.focal_kind = FocalKind::Fixed;
  m.f_px = 3300;
  m.sid_cal_mm = 1000;
  m.domain.views = {{-10, 0, 1000}, {10, 0, 1000}, {0, 20, 1000}};
  m.view_pp = {{480, 390}, {520, 410}, {505, 395}};
  Pose p;
  ASSERT_EQ(reference_eval(m, 10.3, 0.3, 1000, &p), EvalStatus::Ok);  // 0.42 deg from view 1
  Mat3 K;
  K << 3300, 0, 520, 0, 3300, 410, 0, 0, 1;
  expect_pose(m, p, chain(m.kin, 10.3, 0.3), K);
  EXPECT_EQ(p.flags, 0u);
  ASSERT_EQ(reference_eval(m, 0, 0, 1000, &p), EvalStatus::Ok);  // 10 deg from views 0 and 1
  EXPECT_EQ(p.K(0, 2), 480);
  EXPECT_EQ(p.K(1, 2), 390);
  EXPECT_EQ(p.flags, std::uint32_t(kNotCalibratedView));
  expect_pose(m, p, chain(m.kin, 0, 0), (Mat3() << 3300, 0, 480, 0, 3300, 390, 0, 0, 1).finished());
}

TEST(ReferenceEval, PerViewGivesTheNearestCameraAtTheQuerysSid) {
  Model m = m3();
  m.kind = ModelKind::PerView;
  m.domain.views = {{0, 0, 1000}, {0, 0, 1150}, {30, 0, 1000}};
  for (int j = 0; j < 3; ++j) {
    PerViewCamera c;
    c.f = 3000 + 100 * j;
    c.u0 = 500 + j;
    c.v0 = 400 - j;
    c.R = rodrigues(Vec3(0.1 * j, 0.2, -0.1));
    c.t = Vec3(j, 2, 900 + j);
    m.view_cams.push_back(c);
  }
  Pose p;
  ASSERT_EQ(reference_eval(m, 1, 0, 1150.2, &p), EvalStatus::Ok);  // only view 1 is at 1150
  const PerViewCamera& c = m.view_cams[1];
  Mat3 K;
  K << c.f, 0, c.u0, 0, c.f, c.v0, 0, 0, 1;
  expect_pose(m, p, rigid(c.R.transpose(), -c.R.transpose() * c.t), K);
  EXPECT_EQ(p.flags, std::uint32_t(kNotCalibratedView));  // 1 deg away
  ASSERT_EQ(reference_eval(m, 29.9, 0, 1000, &p), EvalStatus::Ok);
  EXPECT_EQ(p.K(0, 0), 3200);
  EXPECT_EQ(p.flags, 0u);
  EXPECT_EQ(reference_eval(m, 0, 0, 1075, &p), EvalStatus::SidNotCalibrated);
}

TEST(ReferenceEval, FlexCorrectsThePoseOnTheRightAndTheFocalAspectAndSkew) {
  Model m = m3();
  m.kind = ModelKind::Flex;
  m.flex.basis.kind = FlexBasisKind::Poly;
  m.flex.basis.order = 1;  // terms 1, x, y
  m.flex.basis.alpha_s = 50;
  m.flex.basis.beta_s = 35;
  m.flex.coef[kFlexRotX] = {1e-3, 2e-3, -1e-3};
  m.flex.coef[kFlexRotZ] = {-2e-3};
  m.flex.coef[kFlexTY] = {0.5, -0.8};
  m.flex.coef[kFlexTZ] = {1.2, 0.3, 0.4};
  m.flex.coef[kFlexFocal] = {2e-3, 0, 1e-3};
  m.flex.coef[kFlexAspect] = {-1e-3};
  m.flex.coef[kFlexSkew] = {0.25, 0.1};
  const auto channel = [&](int c, double x, double y) {
    const double b[3] = {1, x, y};
    double s = 0;
    for (std::size_t j = 0; j < m.flex.coef[c].size(); ++j) s += m.flex.coef[c][j] * b[j];
    return s;
  };
  for (double alpha : {-40.0, 12.0})
    for (double beta : {-20.0, 25.0}) {
      const double x = alpha / 50, y = beta / 35, sid = 1040;
      const Vec3 rot(channel(kFlexRotX, x, y), channel(kFlexRotY, x, y), channel(kFlexRotZ, x, y));
      const Vec3 t(channel(kFlexTX, x, y), channel(kFlexTY, x, y), channel(kFlexTZ, x, y));
      const double fx = m.k_px_per_mm * (sid + m.delta_mm) * (1 + channel(kFlexFocal, x, y));
      const double fy = fx * (1 + channel(kFlexAspect, x, y));
      Mat3 K;
      K << fx, channel(kFlexSkew, x, y), poly(m.u0_poly, alpha, beta), 0, fy,
          poly(m.v0_poly, alpha, beta), 0, 0, 1;
      Pose p;
      ASSERT_EQ(reference_eval(m, alpha, beta, sid, &p), EvalStatus::Ok);
      expect_pose(m, p, chain(m.kin, alpha, beta) * rigid(rodrigues(rot), t), K);
    }
}

TEST(AnglePoly, EvalIsTheNormalisedMonomialsInCoefficientOrder) {
  const AnglePoly p = quadratic(10);
  for (double alpha : {-70.0, 5.0, 33.0})
    for (double beta : {-40.0, -3.0, 12.5}) {
      EXPECT_NEAR(p.eval(alpha, beta), poly(p, alpha, beta), 1e-12);
      const std::vector<double> b = p.basis(alpha, beta);
      ASSERT_EQ(b.size(), 6u);
      const double x = (alpha - 5) / 40, y = (beta + 3) / 25;
      const double want[6] = {1, x, y, x * x, x * y, y * y};
      for (int j = 0; j < 6; ++j) EXPECT_NEAR(b[j], want[j], 1e-15) << j;
    }
  EXPECT_EQ(AnglePoly::term_count(6), 28);
}

}  // namespace
}  // namespace carm::fit
