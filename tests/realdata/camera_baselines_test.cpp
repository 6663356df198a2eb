// The baselines of the real-gantry benchmark (bench/fit/realdata_flex.cpp) on cases whose
// answer is known by hand: the camera table (normalisation, interpolation, extrapolation),
// the DLT camera (a camera this test builds) and the matrix metric. No shared data needed.
#include <gtest/gtest.h>

#include <cmath>

#include "import_projtable/camera_dlt.hpp"
#include "import_projtable/camera_lut.hpp"

using namespace carm::fit;

namespace {

// K [R | t] with skew and aspect, as the real Artis matrices have: R turns by `deg` about
// y, the source 800 mm from the origin.
Mat34 camera(double deg, double skew = 3.0) {
  Mat3 K;
  K << 3900, skew, 610, 0, 3915, 470, 0, 0, 1;
  const Mat3 R = exp_so3(Vec3(0, deg * kDegToRad, 0));
  Mat34 Rt;
  Rt << R, Vec3(4, -3, 800);
  return K * Rt;
}

const Vec3 kOrigin = Vec3::Zero();

double max_abs_diff(const Mat34& a, const Mat34& b) { return (a - b).cwiseAbs().maxCoeff(); }

}  // namespace

TEST(CameraLut, NormalisingRemovesScaleAndSign) {
  const Mat34 P = camera(10);
  const Mat34 n = normalised_camera(P, kOrigin);
  EXPECT_NEAR(n.row(2).head<3>().norm(), 1.0, 1e-15);
  EXPECT_NEAR(n.row(2).dot(kOrigin.homogeneous()), 800.0, 1e-9) << "w is the depth in mm";
  EXPECT_LT(max_abs_diff(normalised_camera(-3.7 * P, kOrigin), n), 1e-12 * n.norm());
  EXPECT_LT(max_abs_diff(normalised_camera(0.01 * P, kOrigin), n), 1e-12 * n.norm());
  EXPECT_THROW(normalised_camera(Mat34::Zero(), kOrigin), std::invalid_argument);
}

TEST(CameraLut, TwoIdenticalMatricesGiveThemBackEverywhere) {
  const Mat34 P = camera(5);
  // The same camera at two scales and signs: one matrix once normalised.
  const CameraLut lut({{-4.0, P}, {6.0, -2.0 * P}}, kOrigin);
  const Mat34 n = normalised_camera(P, kOrigin);
  for (double a : {-4.0, -1.0, 0.0, 6.0, 20.0, -30.0})
    EXPECT_LT(max_abs_diff(lut.at(a), n), 1e-12 * n.norm()) << "alpha " << a;
}

TEST(CameraLut, AtACalibratedAngleItIsThatViewsCamera) {
  // Entries out of order: the table sorts them.
  const CameraLut lut({{20.0, camera(20)}, {-10.0, camera(-10)}, {5.0, camera(5)}}, kOrigin);
  ASSERT_EQ(lut.size(), 3u);
  for (double a : {-10.0, 5.0, 20.0}) {
    const Mat34 n = normalised_camera(camera(a), kOrigin);
    EXPECT_LT(max_abs_diff(lut.at(a), n), 1e-12 * n.norm()) << "alpha " << a;
  }
}

TEST(CameraLut, InterpolatesLinearlyAndExtrapolatesTheEndSegment) {
  // Two matrices already normalised (unit depth row, origin in front): the table's
  // answers are plain weighted sums of them.
  Mat34 A, B;
  A << 1, 0, 0, 10, 0, 1, 0, 20, 0, 0, 1, 800;
  B << 3, 0, 0, 30, 0, 2, 0, 60, 0, 0, 1, 900;
  const CameraLut lut({{0.0, A}, {10.0, B}}, kOrigin);
  EXPECT_LT(max_abs_diff(lut.at(2.5), 0.75 * A + 0.25 * B), 1e-12);
  EXPECT_LT(max_abs_diff(lut.at(5.0), 0.5 * (A + B)), 1e-12);
  EXPECT_LT(max_abs_diff(lut.at(15.0), -0.5 * A + 1.5 * B), 1e-12);
  EXPECT_LT(max_abs_diff(lut.at(-10.0), 2.0 * A - B), 1e-12);
  EXPECT_THROW(CameraLut({}, kOrigin), std::invalid_argument);
  EXPECT_THROW(CameraLut({{1.0, A}, {1.0, B}}, kOrigin), std::invalid_argument);
}

TEST(MatricesTruthError, IsThePixelShiftOfAShiftedCamera) {
  Mat3 shift = Mat3::Identity();
  shift(0, 2) = 3;
  shift(1, 2) = 4;  // every point moves by (3, 4): 5 px
  const std::vector<Vec3> lattice = lattice_around(Vec3::Zero(), 100.0, 3);
  const std::vector<ViewKey> at = {{0, 0, 1200}, {5, 0, 1200}};
  const std::vector<Mat34> truth = {camera(0), camera(5)};
  const TruthSummary same = matrices_truth_error(at, truth, truth, lattice);
  EXPECT_EQ(same.mean_px, 0.0);
  EXPECT_EQ(same.max_px, 0.0);
  const TruthSummary moved =
      matrices_truth_error(at, truth, {truth[0], shift * truth[1]}, lattice);
  ASSERT_EQ(moved.views.size(), 2u);
  EXPECT_NEAR(moved.views[1].mean_px, 5.0, 1e-9);
  EXPECT_NEAR(moved.mean_px, 2.5, 1e-9) << "the mean of the views' means";
  EXPECT_NEAR(moved.worst_view_mean_px, 5.0, 1e-9);
  EXPECT_NEAR(moved.max_px, 5.0, 1e-9);
  EXPECT_THROW(matrices_truth_error(at, truth, {truth[0]}, lattice), std::invalid_argument);
}

TEST(DltCamera, RecoversAKnownCameraWithSkewAndAspect) {
  const Mat34 P = camera(30, 4.8);
  std::vector<Vec3> X;
  std::vector<Eigen::Vector2d> uv, noisy;
  for (const Vec3& x : lattice_around(Vec3(1, 2, 3), 80.0, 6)) {
    X.push_back(x);
    uv.push_back((P * x.homogeneous()).hnormalized());
  }
  const Mat34 fit = dlt_camera(X, uv);
  const Mat34 want = P / P(2, 3);
  EXPECT_LT(max_abs_diff(fit, want), 1e-9 * want.cwiseAbs().maxCoeff());
  // Pixels off by (+-0.1, +-0.1) px (0.141 px each): a least-squares camera (11 parameters
  // from 432 equations) averages most of it out.
  for (std::size_t i = 0; i < uv.size(); ++i)
    noisy.push_back(uv[i] + 0.1 * Eigen::Vector2d(i % 2 ? 1 : -1, i % 3 ? 1 : -1));
  const TruthError e = truth_error_px(P, dlt_camera(X, noisy), X);
  EXPECT_LT(e.mean_px, 0.5 * 0.1 * std::sqrt(2.0));
  EXPECT_GT(e.mean_px, 0.0);
}

TEST(DltCamera, RefusesAPlaneAndTooFewPoints) {
  const Mat34 P = camera(0);
  std::vector<Vec3> X;
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      X.push_back(Vec3(10.0 * i, 10.0 * j, 0));
      uv.push_back((P * X.back().homogeneous()).hnormalized());
    }
  try {
    dlt_camera(X, uv);
    ADD_FAILURE() << "a planar phantom was accepted";
  } catch (const DltError& e) {
    EXPECT_NE(std::string(e.what()).find("one plane"), std::string::npos) << e.what();
  }
  X.resize(5);
  uv.resize(5);
  X[4].z() = 10;  // no longer planar, but only 5 points
  EXPECT_THROW(dlt_camera(X, uv), DltError);
  EXPECT_THROW(dlt_camera(X, {uv[0]}), DltError);
}
