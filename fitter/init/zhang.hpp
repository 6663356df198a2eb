// Zhang's method with constant intrinsics K = [[f, 0, u0], [0, f, v0], [0, 0, 1]] (square
// pixels, no skew, no distortion), written for speed: closed-form start from per-view
// homographies (planar board in Z = 0) or solvePnP from a guessed K (any other phantom),
// then a Levenberg-Marquardt bundle adjustment of (f, u0, v0) and every view's pose that
// eliminates the per-view 6x6 blocks (Schur complement). Internal to carm_init.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/model.hpp"

namespace carm::fit::detail {

struct ZhangViews {
  std::vector<std::vector<Vec3>> X;             // per view: phantom points, mm
  std::vector<std::vector<Eigen::Vector2d>> x;  // per view: image points, px
  int width = 0, height = 0;                    // image size, px
};

struct ZhangOptions {
  bool planar_z0 = true;  // every X has Z = 0: closed-form start
  double f_guess_px = 0;  // required > 0 when !planar_z0; else the fallback when the
                          // closed form has no real solution (near-frontal views); 0: none
  int max_iterations = 30;
  double rel_tol = 1e-10;      // stop when the cost falls by less than this fraction
  double reject_sigmas = 5.0;  // drop points beyond this many robust sigmas (<= 0: keep all)
};

struct ZhangResult {
  double f = 0, u0 = 0, v0 = 0;
  double rms_px = 0, start_rms_px = 0;
  int iterations = 0;
  int rejected = 0;     // points dropped as gross outliers
  std::vector<Mat3> R;  // world -> camera
  std::vector<Vec3> t;
};

// Throws std::runtime_error with a reason when a view gives no pose (degenerate points).
ZhangResult zhang_constant_intrinsics(const ZhangViews& views, const ZhangOptions& opt);

}  // namespace carm::fit::detail
