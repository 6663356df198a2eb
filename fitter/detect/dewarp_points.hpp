// The dewarp step shared by the wire board's and the bead plate's detection: fit
// D(H(X)) to a view's labelled points (dewarp.hpp), keep its inliers, undistort them.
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

}  // namespace carm::fit::detail
