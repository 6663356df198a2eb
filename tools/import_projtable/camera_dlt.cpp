#include "import_projtable/camera_dlt.hpp"

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include <cmath>
#include <string>

namespace carm::fit {

namespace {

double cost_of(const Mat34& P, const std::vector<Vec3>& X, const std::vector<Eigen::Vector2d>& uv) {
  double c = 0;
  for (std::size_t i = 0; i < X.size(); ++i)
    c += ((P.leftCols<3>() * X[i] + P.col(3)).hnormalized() - uv[i]).squaredNorm();
  return c;
}

// Levenberg-Marquardt over P's entries but P(2, 3), which stays 1 (the gauge).
Mat34 refined(Mat34 P, const std::vector<Vec3>& X, const std::vector<Eigen::Vector2d>& uv) {
  double cost = cost_of(P, X, uv), lambda = 1e-3;
  for (int it = 0; it < 50; ++it) {
    Eigen::Matrix<double, 11, 11> JtJ = Eigen::Matrix<double, 11, 11>::Zero();
    Eigen::Matrix<double, 11, 1> Jtr = Eigen::Matrix<double, 11, 1>::Zero();
    for (std::size_t i = 0; i < X.size(); ++i) {
      const Eigen::Vector4d Xh = X[i].homogeneous();
      const Eigen::Vector3d x = P * Xh;
      const Eigen::Vector2d r = x.hnormalized() - uv[i];
      // d(u, v) / d(rows 0, 1, 2 of P): u = x0 / x2, v = x1 / x2.
      Eigen::Matrix<double, 2, 12> J = Eigen::Matrix<double, 2, 12>::Zero();
      J.block<1, 4>(0, 0) = Xh.transpose() / x(2);
      J.block<1, 4>(1, 4) = Xh.transpose() / x(2);
      J.block<1, 4>(0, 8) = -x(0) / (x(2) * x(2)) * Xh.transpose();
      J.block<1, 4>(1, 8) = -x(1) / (x(2) * x(2)) * Xh.transpose();
      const Eigen::Matrix<double, 2, 11> Jr = J.leftCols<11>();  // entry 11 is P(2, 3)
      JtJ += Jr.transpose() * Jr;
      Jtr += Jr.transpose() * r;
    }
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 11, 11> A = JtJ;
      A.diagonal() *= 1.0 + lambda;
      const Eigen::Matrix<double, 11, 1> step = -A.ldlt().solve(Jtr);
      Mat34 trial = P;
      for (int k = 0; k < 11; ++k) trial(k / 4, k % 4) += step(k);
      const double c = cost_of(trial, X, uv);
      if (c < cost) {
        const bool converged = cost - c <= 1e-14 * cost;
        P = trial;
        cost = c;
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
        if (converged) return P;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return P;
}

}  // namespace

Mat34 dlt_camera(const std::vector<Vec3>& X, const std::vector<Eigen::Vector2d>& uv) {
  if (X.size() != uv.size())
    throw DltError("dlt_camera: " + std::to_string(X.size()) + " points but " +
                   std::to_string(uv.size()) + " pixels");
  if (X.size() < 6)
    throw DltError("dlt_camera: " + std::to_string(X.size()) +
                   " points; a 3x4 camera needs at least 6");
  {  // a plane (or a line) of points leaves the DLT's null space more than one-dimensional
    Vec3 c = Vec3::Zero();
    for (const Vec3& p : X) c += p;
    c /= double(X.size());
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    for (const Vec3& p : X) S += (p - c) * (p - c).transpose();
    const Eigen::Vector3d ev = Eigen::JacobiSVD<Eigen::Matrix3d>(S).singularValues();
    if (ev(2) < 1e-8 * ev(0))
      throw DltError("dlt_camera: the points lie in one plane; a planar phantom determines a "
                     "homography, not a 3x4 camera");
  }
  const Mat34 P = linear_dlt(X, uv);
  if (!(std::abs(P(2, 3)) > 1e-12 * P.norm()))
    throw DltError("dlt_camera: the world origin lies in the camera's focal plane; the "
                   "P(2, 3) = 1 gauge needs it in front");
  return refined(P / P(2, 3), X, uv);
}

}  // namespace carm::fit
