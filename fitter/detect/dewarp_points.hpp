// The dewarp steps shared by the wire board's and the bead plate's detection: fit D(H(X))
// to a view's labelled points (dewarp.hpp), or apply the dewarp plate's polynomial of the
// view's position (plate_dewarp.hpp).
#pragma once

#include <Eigen/Core>
#include <map>

#include "detect/detect.hpp"

namespace carm::fit::detail {

// det->points (labelled; ids in `points`) are replaced by their undistorted inliers and
// det->dewarp is set. false: the dewarp was refused; det->reason says why and the points
// are cleared.
bool dewarp_labelled_points(ViewDetection* det, const std::map<int, Eigen::Vector3d>& points,
                            int width, int height, const DewarpOptions& opt);

// det->points undistorted by the plate's dewarp; a point outside the plate's data is
// dropped (a polynomial is not to be trusted beyond it).
void apply_plate_dewarp(ViewDetection* det, const PolynomialDewarp& dewarp);

}  // namespace carm::fit::detail
