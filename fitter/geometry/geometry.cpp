#include "geometry/geometry.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

#include <cmath>
#include <stdexcept>

namespace carm::fit {

namespace {
// Below this angle the series of sin(t)/t, (1-cos t)/t^2, (t-sin t)/t^3 to t^2 are exact to
// rounding (the next terms are below 1e-18), and the closed forms lose digits.
constexpr double kSeriesAngle = 1e-4;
}  // namespace

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Mat3 exp_so3(const Vec3& w) {
  const double t2 = w.squaredNorm(), t = std::sqrt(t2);
  const double a = t < kSeriesAngle ? 1 - t2 / 6 : std::sin(t) / t;
  const double b = t < kSeriesAngle ? 0.5 - t2 / 24 : (1 - std::cos(t)) / t2;
  const Mat3 S = skew(w);
  return Mat3::Identity() + a * S + b * S * S;
}

Vec3 log_so3(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);  // through the quaternion: stable near 0 and near pi
  return aa.angle() * aa.axis();
}

Mat3 so3_right_jacobian(const Vec3& w) {
  const double t2 = w.squaredNorm(), t = std::sqrt(t2);
  const double b = t < kSeriesAngle ? 0.5 - t2 / 24 : (1 - std::cos(t)) / t2;
  const double c = t < kSeriesAngle ? 1.0 / 6 - t2 / 120 : (t - std::sin(t)) / (t2 * t);
  const Mat3 S = skew(w);
  return Mat3::Identity() - b * S + c * S * S;
}

Mat3 nearest_rotation(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Mat4 rigid(const Mat3& R, const Vec3& t) {
  Mat4 T = Mat4::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

Mat4 rigid_inverse(const Mat4& T) {
  const Mat3 Rt = T.topLeftCorner<3, 3>().transpose();
  return rigid(Rt, -Rt * T.topRightCorner<3, 1>());
}

bool project(const Mat34& P, const Vec3& X, Eigen::Vector2d* uv) {
  const Vec3 h = P.leftCols<3>() * X + P.col(3);
  if (!(h.z() > 0.0)) return false;
  *uv = h.hnormalized();
  return true;
}

Ray central_ray(const Mat34& P) {
  const Mat3 M = P.leftCols<3>();
  const double det = M.determinant();
  if (!std::isfinite(det) || det == 0.0)
    throw std::invalid_argument("central_ray: singular camera matrix");
  Ray ray;
  ray.origin = -M.partialPivLu().solve(P.col(3));
  // For P = s K [R | t] the last row of M is s * (the camera z axis in the world) and
  // det M has the sign of s.
  ray.direction = (det > 0 ? 1.0 : -1.0) * M.row(2).transpose().normalized();
  return ray;
}

Vec3 rays_centre(const std::vector<Ray>& rays) {
  if (rays.empty()) throw std::invalid_argument("rays_centre: no rays");
  Mat3 A = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  for (const Ray& r : rays) {
    const Mat3 Q = Mat3::Identity() - r.direction * r.direction.transpose();
    A += Q;
    b += Q * r.origin;
  }
  A += 1e-9 * static_cast<double>(rays.size()) * Mat3::Identity();  // pull towards 0
  return A.ldlt().solve(b);
}

std::vector<Vec3> lattice_around(const Vec3& centre, double half_span_mm, int n) {
  if (n < 2) throw std::invalid_argument("lattice_around: n must be >= 2");
  std::vector<Vec3> pts;
  pts.reserve(static_cast<std::size_t>(n) * n * n);
  const double step = 2.0 * half_span_mm / (n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        pts.push_back(centre + Vec3(-half_span_mm + i * step, -half_span_mm + j * step,
                                    -half_span_mm + k * step));
  return pts;
}

namespace {

// The similarity that moves the points' centroid to 0 and their mean distance to sqrt(D)
// (Hartley); its scale is > 0, so it never changes the sign of a determinant.
template <int D>
Eigen::Matrix<double, D + 1, D + 1> hartley_normaliser(
    const std::vector<Eigen::Matrix<double, D, 1>>& p) {
  Eigen::Matrix<double, D, 1> c = Eigen::Matrix<double, D, 1>::Zero();
  for (const auto& x : p) c += x;
  c /= double(p.size());
  double mean = 0;
  for (const auto& x : p) mean += (x - c).norm();
  mean /= double(p.size());
  const double s = mean > 0 ? std::sqrt(double(D)) / mean : 1.0;
  Eigen::Matrix<double, D + 1, D + 1> T = Eigen::Matrix<double, D + 1, D + 1>::Identity();
  T.template topLeftCorner<D, D>() *= s;
  T.template topRightCorner<D, 1>() = -s * c;
  return T;
}

}  // namespace

Mat34 linear_dlt(const std::vector<Vec3>& X, const std::vector<Eigen::Vector2d>& uv) {
  if (X.size() != uv.size() || X.size() < 6)
    throw std::invalid_argument("linear_dlt: needs as many pixels as points, at least 6");
  const Eigen::Matrix3d T2 = hartley_normaliser<2>(uv);
  const Eigen::Matrix4d T3 = hartley_normaliser<3>(X);
  const int n = int(X.size());
  Eigen::MatrixXd A(2 * n, 12);
  for (int i = 0; i < n; ++i) {
    const Eigen::RowVector4d x = (T3 * X[i].homogeneous()).transpose();
    const Eigen::Vector3d p = T2 * uv[i].homogeneous();  // p.z() = 1: T2 is a similarity
    A.row(2 * i) << x, Eigen::RowVector4d::Zero(), -p.x() * x;
    A.row(2 * i + 1) << Eigen::RowVector4d::Zero(), x, -p.y() * x;
  }
  const Eigen::Matrix<double, 12, 1> h =
      Eigen::JacobiSVD<Eigen::MatrixXd>(A, Eigen::ComputeFullV).matrixV().col(11);
  Mat34 Pn;
  Pn << h.segment<4>(0).transpose(), h.segment<4>(4).transpose(), h.segment<4>(8).transpose();
  return T2.inverse() * Pn * T3;
}

}  // namespace carm::fit
