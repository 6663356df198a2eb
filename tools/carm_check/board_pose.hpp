// One rigid pose of the board shared by every view of a check: the model stays fixed (its
// P per view), the board did not move between the views, so 6 unknowns explain all the
// points. Initialised per view by PnP with the model's K (each view's board pose in the
// camera, taken to the world through the model's R, t), the candidate that explains all
// views best is kept, then Levenberg-Marquardt on every point of every view.
#pragma once

#include "model/model.hpp"

#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

// One view of the check: the model's camera and the board's points seen in it.
struct PoseView {
  Mat34 P = Mat34::Zero();           // the model's P at the view's read-out
  Mat3 K = Mat3::Identity();         // its K, and its world -> camera R, t (for PnP)
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  std::vector<Vec3> board_mm;        // the points on the board, board frame
  std::vector<Eigen::Vector2d> uv;   // where they were seen, px
};

// board -> world: X_w = R X_b + t.
struct RigidPose {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
};

struct BoardPoseFit {
  RigidPose pose;
  int init_view = -1;        // the view whose PnP started the solve
  double initial_rms_px = 0; // over every point, at that start
  double rms_px = 0;         // at the end
  int iterations = 0;
  bool converged = false;    // the step or the cost change fell below its tolerance
};

// No view gives a PnP pose, or too few points in all.
struct BoardPoseError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Needs at least one view with 6 points or more; throws BoardPoseError otherwise.
BoardPoseFit fit_board_pose(const std::vector<PoseView>& views);

// observed - projected, px, for every point of `view` under `pose`; NaN for a point at or
// behind the source.
std::vector<Eigen::Vector2d> pose_residuals(const PoseView& view, const RigidPose& pose);

}  // namespace carm::fit
