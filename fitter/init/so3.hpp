// Rotation helpers the initialisation and the input checks share (fitter/init only).
#pragma once

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "model/model.hpp"

namespace carm::fit::init_detail {

// The rotation vector (axis * angle, rad) of R.
inline Vec3 log_so3(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// The rotation nearest (Frobenius) to M: the chordal L2 mean of rotations whose sum is M,
// and the Procrustes rotation Q maximising trace(Q M^T).
inline Mat3 project_to_so3(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace carm::fit::init_detail
