// The dewarp steps shared by the wire board's and the bead plate's detection: fit D(H(X))
// to a view's labelled points (dewarp.hpp), or apply the dewarp plate's polynomial of the
// view's position (plate_dewarp.hpp).
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "detect/detect.hpp"

namespace carm::fit::detail {

// det->points (labelled; ids in `points`) are replaced by their undistorted inliers and
// det->dewarp is set. false: the dewarp was refused; det->reason says why and the points
// are cleared.
bool dewarp_labelled_points(ViewDetection* det, const std::map<int, Eigen::Vector3d>& points,
                            int width, int height, const DewarpOptions& opt);

// Image points (labelled points or blobs: anything with u, v) undistorted by the plate's
// dewarp; a point outside the plate's data is dropped (a polynomial is not to be trusted
// beyond it).
template <class Point>
void apply_plate_dewarp(std::vector<Point>* points, const PolynomialDewarp& dewarp) {
  std::vector<Point> kept;
  for (Point p : *points) {
    const Eigen::Vector2d q(p.u, p.v);
    if (!dewarp.covers(q, 0)) continue;
    const Eigen::Vector2d u = dewarp.apply(q);
    p.u = u.x(), p.v = u.y();
    kept.push_back(p);
  }
  *points = std::move(kept);
}

// Why a view cannot be detected under opt.plate_dewarp: its position's plate image was
// refused ("" when there is no plate dewarp or it is usable).
std::string refused_plate_dewarp(const DetectOptions& opt);

}  // namespace carm::fit::detail
