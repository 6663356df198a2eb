// Per-view dewarp of image-intensifier distortion, fitted from the labelled crossings alone.
// The board is planar and its wires straight, so undistorted image points are exactly a
// homography of the board's (X, Y). The fit is image = D(H(X)) with H a homography and D
// a low-order distortion about a centre; the points are then undistorted through D^-1.
// docs/detection.md ("Dewarp") describes the model and the guard.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace carm::fit {

// D: undistorted -> distorted image point, about the centre c, with rho = |p - c| / scale:
//   D(p) = c + (1 + k1 rho^2 + k2 rho^4) Rot(s rho^2) (p - c).
// k1 > 0 is pincushion; s (rad) is the S-distortion's rotation at rho = 1.
struct Distortion {
  double cx = 0, cy = 0;  // centre, px
  double k1 = 0, k2 = 0;  // radial
  double s = 0;           // rotation growing with rho^2, rad
  double scale = 1;       // normalising radius, px (fixed: half the smaller image side)
};

Eigen::Vector2d distort(const Distortion& d, const Eigen::Vector2d& undistorted);
// D^-1 by Newton iteration (converges to ~1e-12 px for any distortion that stays monotone
// over the field).
Eigen::Vector2d undistort(const Distortion& d, const Eigen::Vector2d& distorted);

struct DewarpOptions {
  int min_points = 40;             // fewer: refused
  double min_reach = 0.45;         // the farthest point must be at least this * scale from the centre
  double min_hull_fraction = 0.2;  // convex hull of the points / (pi scale^2): at least this
  double max_rms_px = 0.5;         // fit rms above this after the fit: refused
  double outlier_px = 1.5;         // points farther than this from D(H(X)) are left out of the fit
};

struct DewarpResult {
  bool ok = false;
  std::string reason;             // why the dewarp was refused ("" when ok)
  Distortion distortion;          // fitted D
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();  // board (X, Y, 1) -> undistorted px
  double rms_before_px = 0;       // plain homography fit of all points
  double rms_after_px = 0;        // D(H(X)) fit of the inliers
  int n_points = 0, n_inliers = 0;
  std::vector<bool> inlier;             // per input point
  std::vector<Eigen::Vector2d> undistorted;  // D^-1 of every input point (when ok)
};

// board_xy[i] (mm, the board's plane) was seen at image[i] (px) in a width x height image.
DewarpResult fit_dewarp(const std::vector<Eigen::Vector2d>& board_xy,
                        const std::vector<Eigen::Vector2d>& image, int width, int height,
                        const DewarpOptions& opt = DewarpOptions());

}  // namespace carm::fit
