// A general 3x4 camera from a 3-D phantom's points and their pixels, with no model behind
// it: the lookup-table baseline of the real-gantry benchmark (bench/fit/realdata_flex.cpp)
// builds its table from these. The real matrices have skew and aspect that carm's per-view
// cameras (square pixels, no skew) cannot express; an 11-parameter camera can.
#pragma once

#include "geometry/geometry.hpp"

#include <stdexcept>
#include <vector>

namespace carm::fit {

struct DltError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Hartley's normalised DLT, then Levenberg-Marquardt on the reprojection error (px) over
// the 11 parameters with P(2, 3) = 1. Inputs: X (world mm) and uv (px), parallel, >= 6
// points not all in one plane (a plane gives a homography only). Returns P scaled to
// P(2, 3) = 1. Throws DltError naming what is wrong with the points.
Mat34 dlt_camera(const std::vector<Vec3>& X, const std::vector<Eigen::Vector2d>& uv);

}  // namespace carm::fit
