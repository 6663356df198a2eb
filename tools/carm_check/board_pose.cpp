#include "board_pose.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <cmath>
#include <limits>

namespace carm::fit {

namespace {

constexpr int kMaxIterations = 100;
constexpr double kStepTolerance = 1e-12;  // relative, on the parameters
constexpr double kCostTolerance = 1e-14;  // relative decrease

// Sum of squared residuals over every point; points behind the source cost +inf.
double cost(const std::vector<PoseView>& views, const RigidPose& pose, std::size_t* n = nullptr) {
  double s = 0;
  std::size_t count = 0;
  for (const PoseView& v : views)
    for (const Eigen::Vector2d& r : pose_residuals(v, pose)) {
      if (!std::isfinite(r.x())) return std::numeric_limits<double>::infinity();
      s += r.squaredNorm();
      ++count;
    }
  if (n) *n = count;
  return s;
}

// The board pose in view `v`'s camera by PnP with the model's K, taken to the world.
bool pnp_candidate(const PoseView& v, RigidPose* out) {
  if (v.board_mm.size() < 6) return false;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (std::size_t i = 0; i < v.board_mm.size(); ++i) {
    obj.emplace_back(v.board_mm[i].x(), v.board_mm[i].y(), v.board_mm[i].z());
    img.emplace_back(v.uv[i].x(), v.uv[i].y());
  }
  cv::Matx33d K;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) K(i, j) = v.K(i, j);
  cv::Vec3d rvec, tvec;
  try {
    if (!cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE))
      return false;
  } catch (const cv::Exception&) {
    return false;  // degenerate points (all on a line): another view may do
  }
  cv::Matx33d Rb;
  cv::Rodrigues(rvec, Rb);
  Mat3 R_cam_board;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R_cam_board(i, j) = Rb(i, j);
  const Vec3 t_cam_board(tvec[0], tvec[1], tvec[2]);
  // X_cam = R X_w + t  =>  X_w = R^T (X_cam - t).
  out->R = v.R.transpose() * R_cam_board;
  out->t = v.R.transpose() * (t_cam_board - v.t);
  return out->R.allFinite() && out->t.allFinite();
}

}  // namespace

std::vector<Eigen::Vector2d> pose_residuals(const PoseView& view, const RigidPose& pose) {
  std::vector<Eigen::Vector2d> r;
  r.reserve(view.board_mm.size());
  for (std::size_t i = 0; i < view.board_mm.size(); ++i) {
    Eigen::Vector2d uv;
    if (project(view.P, pose.R * view.board_mm[i] + pose.t, &uv))
      r.push_back(view.uv[i] - uv);
    else
      r.emplace_back(std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::quiet_NaN());
  }
  return r;
}

BoardPoseFit fit_board_pose(const std::vector<PoseView>& views) {
  BoardPoseFit fit;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < views.size(); ++j) {
    RigidPose cand;
    if (!pnp_candidate(views[j], &cand)) continue;
    const double c = cost(views, cand);
    if (c < best) {
      best = c;
      fit.pose = cand;
      fit.init_view = static_cast<int>(j);
    }
  }
  if (fit.init_view < 0)
    throw BoardPoseError("no view gives a board pose (each needs 6 points or more, not on "
                         "one line, in front of the source)");
  std::size_t n = 0;
  cost(views, fit.pose, &n);
  fit.initial_rms_px = std::sqrt(best / n);

  // Levenberg-Marquardt on (w, dt): R <- exp(w) R, t <- t + dt; so Y = R X + t moves by
  // w x (R X) + dt, and d(uv)/dY = (P_row0 - u P_row2, P_row1 - v P_row2) / h2.
  double lambda = 1e-3, current = best;
  for (fit.iterations = 0; fit.iterations < kMaxIterations; ++fit.iterations) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (const PoseView& v : views)
      for (std::size_t i = 0; i < v.board_mm.size(); ++i) {
        const Vec3 RX = fit.pose.R * v.board_mm[i];
        const Vec3 Y = RX + fit.pose.t;
        const Vec3 h = v.P.leftCols<3>() * Y + v.P.col(3);
        const double u = h.x() / h.z(), w = h.y() / h.z();
        Eigen::Matrix<double, 2, 3> dY;
        dY.row(0) = (v.P.row(0).head<3>() - u * v.P.row(2).head<3>()) / h.z();
        dY.row(1) = (v.P.row(1).head<3>() - w * v.P.row(2).head<3>()) / h.z();
        Eigen::Matrix<double, 2, 6> J;
        J.leftCols<3>() = -dY * skew(RX);
        J.rightCols<3>() = dY;
        const Eigen::Vector2d r = v.uv[i] - Eigen::Vector2d(u, w);  // observed - model
        H += J.transpose() * J;
        g += J.transpose() * r;
      }
    bool improved = false;
    for (int tries = 0; tries < 20 && !improved; ++tries) {
      Eigen::Matrix<double, 6, 6> A = H;
      A.diagonal() *= 1.0 + lambda;
      const Eigen::Matrix<double, 6, 1> step = A.ldlt().solve(g);
      RigidPose next;
      const Vec3 w = step.head<3>();
      next.R = exp_so3(w) * fit.pose.R;
      next.t = fit.pose.t + step.tail<3>();
      const double c = cost(views, next);
      if (c < current) {
        const double decrease = (current - c) / std::max(current, 1e-300);
        const double size = step.norm() / (1.0 + fit.pose.t.norm());
        fit.pose = next;
        current = c;
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
        if (decrease < kCostTolerance || size < kStepTolerance) fit.converged = true;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) fit.converged = true;  // no step lowers the cost: at the minimum
    if (fit.converged) break;
  }
  fit.rms_px = std::sqrt(current / n);
  return fit;
}

}  // namespace carm::fit
