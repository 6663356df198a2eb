// fitter/geometry on its own: each formula against an independent construction (Eigen's
// AngleAxis, finite differences, hand-built cameras).
#include "geometry/geometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace carm::fit {
namespace {

double max_abs(const Eigen::MatrixXd& M) { return M.cwiseAbs().maxCoeff(); }

TEST(Geometry, ExpMatchesAngleAxisAtEveryScale) {
  const Vec3 axis = Vec3(0.3, -0.8, 0.5).normalized();
  // Across the series threshold (1e-4) and up to pi.
  for (double t : {0.0, 1e-300, 1e-12, 1e-8, 9.99e-5, 1e-4, 1.01e-4, 1e-3, 0.1, 1.0, 3.0, kPi}) {
    const Mat3 ref = Eigen::AngleAxisd(t, axis).toRotationMatrix();
    EXPECT_LE(max_abs(exp_so3(t * axis) - ref), 4e-16) << "angle " << t;
  }
}

TEST(Geometry, LogInvertsExpUpToPi) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 200; ++k) {
    const Vec3 axis = Vec3(u(rng), u(rng), u(rng)).normalized();
    const double t = std::fabs(u(rng)) * (kPi - 1e-6);
    const Vec3 w = t * axis;
    EXPECT_LE((log_so3(exp_so3(w)) - w).norm(), 1e-9 + 1e-12 * t) << "angle " << t;
  }
  EXPECT_EQ(log_so3(Mat3::Identity()).norm(), 0.0);
  EXPECT_NEAR(log_so3(exp_so3(Vec3(1e-9, 0, 0))).x(), 1e-9, 1e-24);
}

TEST(Geometry, RightJacobianAgainstFiniteDifferences) {
  // exp(w + d) = exp(w) exp(Jr(w) d) + O(|d|^2), at large and at series-range angles.
  for (const Vec3& w : {Vec3(0.4, -1.1, 0.7), Vec3(3e-5, -1e-5, 2e-5), Vec3::Zero().eval()}) {
    const Mat3 Jr = so3_right_jacobian(w);
    for (int i = 0; i < 3; ++i) {
      const double h = 1e-6;
      const Vec3 d = h * Vec3::Unit(i);
      const Vec3 got = log_so3(exp_so3(w).transpose() * exp_so3(w + d)) / h;
      EXPECT_LE((got - Jr.col(i)).norm(), 1e-6) << "w " << w.transpose() << " column " << i;
    }
  }
}

TEST(Geometry, NearestRotationIsARotationAndNeverAReflection) {
  const Mat3 R = exp_so3(Vec3(0.2, 0.5, -0.3));
  Mat3 noisy = R;
  noisy(0, 1) += 1e-3;
  noisy(2, 0) -= 2e-3;
  const Mat3 Q = nearest_rotation(noisy);
  EXPECT_NEAR(Q.determinant(), 1.0, 1e-12);
  EXPECT_LE(max_abs(Q * Q.transpose() - Mat3::Identity()), 1e-12);
  EXPECT_LE(max_abs(Q - R), 2e-3);
  // A reflection's nearest rotation has determinant +1 as well.
  Mat3 F = R;
  F.col(2) *= -1;
  EXPECT_NEAR(nearest_rotation(F).determinant(), 1.0, 1e-12);
  // The mean of rotations about one axis is the rotation by the mean angle.
  const Vec3 a = Vec3(0, 0, 1);
  EXPECT_LE(max_abs(nearest_rotation(exp_so3(0.1 * a) + exp_so3(0.3 * a)) - exp_so3(0.2 * a)), 1e-12);
}

TEST(Geometry, RigidInverse) {
  const Mat4 T = rigid(exp_so3(Vec3(0.3, -0.2, 1.0)), Vec3(10, -20, 300));
  EXPECT_LE(max_abs(rigid_inverse(T) * T - Mat4::Identity()), 1e-12);
  EXPECT_LE(max_abs(rigid_inverse(T) - T.inverse()), 1e-12);
}

// A camera built by hand: source at C, looking along the world -y, f 2500 px.
Mat34 hand_camera(const Vec3& C, double scale) {
  Mat3 R;  // world -> camera: camera z = world -y, camera x = world x, camera y = world z
  R << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  Mat3 K;
  K << 2500, 0, 512, 0, 2500, 480, 0, 0, 1;
  Mat34 P;
  P.leftCols<3>() = K * R;
  P.col(3) = -K * R * C;
  return scale * P;
}

TEST(Geometry, ProjectAndCentralRayOfAHandBuiltCamera) {
  const Vec3 C(5, 700, -3);
  for (double s : {1.0, 0.01, -3.0}) {
    const Ray r = central_ray(hand_camera(C, s));
    EXPECT_LE((r.origin - C).norm(), 1e-9) << "scale " << s;
    EXPECT_LE((r.direction - Vec3(0, -1, 0)).norm(), 1e-12) << "scale " << s;
  }
  Eigen::Vector2d uv;
  ASSERT_TRUE(project(hand_camera(C, 1), C + Vec3(0, -1000, 0), &uv));  // on the axis
  EXPECT_LE((uv - Eigen::Vector2d(512, 480)).norm(), 1e-9);
  EXPECT_FALSE(project(hand_camera(C, 1), C + Vec3(0, 10, 0), &uv));  // behind the source
  EXPECT_THROW(central_ray(Mat34::Zero()), std::invalid_argument);
}

// The DLT of a hand-built camera's exact pixels of a 3-D lattice is that camera up to scale
// and sign, a mirrored one (negative determinant) included; too few points are refused.
TEST(Geometry, LinearDltRecoversAHandBuiltCameraUpToScale) {
  const Vec3 C(5, 700, -3);
  const std::vector<Vec3> X = lattice_around(Vec3(10, -20, 30), 100.0, 3);
  Mat34 mirror = Mat34::Zero();  // u' = 1023 - u applied to the camera
  mirror << -1, 0, 1023, 0, 0, 1, 0, 0, 0, 0, 1, 0;
  for (const Mat34& truth :
       {Mat34(hand_camera(C, 1)), Mat34(mirror.leftCols<3>() * hand_camera(C, 1))}) {
    std::vector<Eigen::Vector2d> uv;
    for (const Vec3& x : X) uv.push_back((truth * x.homogeneous()).hnormalized());
    const Mat34 P = linear_dlt(X, uv);
    const double scale = P.cwiseProduct(truth).sum() / truth.squaredNorm();  // least squares
    EXPECT_LE(max_abs(P / scale - truth) / max_abs(truth), 1e-9);
    EXPECT_GT(truth.leftCols<3>().determinant() * (P / scale).leftCols<3>().determinant(), 0);
  }
  EXPECT_THROW(linear_dlt(std::vector<Vec3>(5, Vec3::Zero()), std::vector<Eigen::Vector2d>(5)),
               std::invalid_argument);
}

TEST(Geometry, RaysCentreAndLattice) {
  const Vec3 iso(1, 2, 3);
  std::vector<Ray> rays;
  for (const Vec3& d : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.6, 0, 0.8)}) rays.push_back({iso - 800 * d, d});
  EXPECT_LE((rays_centre(rays) - iso).norm(), 1e-5);  // the 1e-9 pull moves it by ~1e-6
  EXPECT_THROW(rays_centre({}), std::invalid_argument);
  const std::vector<Vec3> L = lattice_around(iso, 100, 5);
  ASSERT_EQ(L.size(), 125u);
  EXPECT_LE((L.front() - (iso - Vec3(100, 100, 100))).norm(), 1e-12);
  EXPECT_LE((L.back() - (iso + Vec3(100, 100, 100))).norm(), 1e-12);
  EXPECT_THROW(lattice_around(iso, 100, 1), std::invalid_argument);
}

}  // namespace
}  // namespace carm::fit
