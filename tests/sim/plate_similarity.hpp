// The least-squares similarity of one plate-on-detector view, for the tests of (31):
// u = a X - b Y + tx, v = b X + a Y + ty over the view's points (plate frame, Z = 0).
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <map>

#include "dataset/dataset.hpp"
#include "model/model.hpp"

namespace carm::fit {

struct PlateSimilarity {
  Eigen::Vector4d abt;  // (a, b, tx, ty)
  double residual_px;   // norm of the residual over all coordinates (0 for an exact similarity)
  double scale() const { return std::hypot(abt(0), abt(1)); }  // m = f / d of (31)
  double angle_rad() const { return std::atan2(abt(1), abt(0)); }
};

inline PlateSimilarity plate_similarity(const DatasetView& v, const std::map<int, Vec3>& phantom) {
  Eigen::MatrixXd M(2 * v.points.size(), 4);
  Eigen::VectorXd y(2 * v.points.size());
  for (std::size_t i = 0; i < v.points.size(); ++i) {
    const Vec3& X = phantom.at(v.points[i].id);
    M.row(2 * i) << X.x(), -X.y(), 1, 0;
    M.row(2 * i + 1) << X.y(), X.x(), 0, 1;
    y(2 * i) = v.points[i].u;
    y(2 * i + 1) = v.points[i].v;
  }
  PlateSimilarity s;
  s.abt = M.colPivHouseholderQr().solve(y);
  s.residual_px = (M * s.abt - y).norm();
  return s;
}

}  // namespace carm::fit
