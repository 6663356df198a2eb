// The renderer's shared stages, for the board (xray_sim.cpp) and the bead phantoms
// (beads_render.cpp): the ray geometry of a projection matrix, and everything after the
// geometry (supersampling, intensifier, clutter, collimator, blur, Poisson noise, bits,
// invert), which is the same for every phantom.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "model/model.hpp"
#include "xray_sim/xray_sim.hpp"

namespace carm::fit::detail {

// The rays of P (world mm -> homogeneous px): from the source C along Minv (u, v, 1).
struct Camera {
  Eigen::Matrix3d Minv;
  Eigen::Vector3d C;
  void set(const Mat34& P) {
    const Eigen::Matrix3d M = P.leftCols<3>();
    if (std::abs(M.determinant()) < 1e-300)
      throw std::invalid_argument("x-ray render: P is singular");
    Minv = M.inverse();
    C = -Minv * P.col(3);
  }
  // Unit direction of the ray through (u, v), from the source through the pixel.
  Eigen::Vector3d direction(double u, double v) const {
    return (Minv * Eigen::Vector3d(u, v, 1.0)).normalized();
  }
  // Board-plane hit and unit direction of the ray through (u, v); false when parallel or behind.
  bool hit(double u, double v, double* x, double* y, Eigen::Vector3d* dir) const {
    Eigen::Vector3d d = Minv * Eigen::Vector3d(u, v, 1.0);
    if (std::abs(d.z()) < 1e-12) return false;
    const double t = -C.z() / d.z();
    if (t <= 0)
      return false;  // sign of d fixed so that it points from the source through the pixel
    *x = C.x() + t * d.x();
    *y = C.y() + t * d.y();
    *dir = d.normalized();
    return true;
  }
};

// The ray through a pixel goes from the source along +Minv (u, v, 1) when det(M) > 0; a P of
// the opposite overall sign describes the same camera.
Mat34 normalise_sign(const Mat34& P);

// sum(mu * length) along the ray through the undistorted pixel position (u, v); 0 when the
// ray meets nothing. Called from several threads at once: must not write shared state.
using LineIntegral = std::function<double(double u, double v)>;

// One image from the phantom's line integrals under `opt` (render_xray's contract).
cv::Mat render_line_integrals(const LineIntegral& line_integral, const XrayOptions& opt);

}  // namespace carm::fit::detail
