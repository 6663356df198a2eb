// The jobs of FitContext::finish, one file each: what is reported about a fitted chain and
// the Model that is written. Internal to fitter/calib. Each takes the problem at its
// solution and reads state indices from its layout (ChainProblem::block), never from names.
#pragma once

#include "calib/calibrate.hpp"
#include "calib/chain_problem.hpp"
#include "calib/fit_tools.hpp"
#include "solve/block_lm.hpp"

#include <string>
#include <vector>

namespace carm::fit {

// The ranges of the angles and SIDs of a fit's views: the calibrated domain.
struct ViewRange {
  double alpha_min = 0, alpha_max = 0, beta_min = 0, beta_max = 0, sid_min = 0, sid_max = 0;
};
ViewRange view_range(const ChainData& d);

// World -> homogeneous px of a per-view camera, and of view j of a chain problem.
Mat34 camera_matrix(const PerViewCamera& c);
Mat34 camera_of(const ChainProblem& p, int j);

// residual_figures.cpp. Per-point residuals of the per-view cameras (gross for a point
// behind a camera), and the figures of residuals `r` with mask `active`: per-view rows,
// rejections, rms / mean / max and the point count, into `res`.
std::vector<Eigen::Vector2d> per_view_residuals(const ChainData& d,
                                                const std::vector<PerViewCamera>& cams);
double rms_of_active(const std::vector<Eigen::Vector2d>& r, const std::vector<bool>& active);
void residual_figures(const ChainData& d, const std::vector<Eigen::Vector2d>& r,
                      const std::vector<bool>& active, FitResult* res);

// parameter_table.cpp. Every global parameter with its 1-sigma (0 when held, with the
// reason), and the per-view principal points of M1.
std::vector<ParamReport> parameter_table(const ChainProblem& p, const solve::Covariance& cov,
                                         const std::vector<HeldParam>& held);

// axis_check.cpp. (32)-(33): the alpha and beta rotations recovered from each view's own
// camera against the fitted chain.
// An angle within tol.same_angle_deg of 0 shows no axis (its axis error is -1).
std::vector<AxisCheckRow> axis_check(const ChainData& d, const Kinematics& kin,
                                     const std::vector<PerViewCamera>& cams, const Tolerances& tol);

// projection_uncertainty.cpp. 1-sigma reprojection uncertainty (covariance propagated
// through the analytic Jacobian) on a lattice around the isocentre, at a 5 x 5 grid of
// orientations from 15 deg beyond the calibrated range on each side, at `sid`. M1 uses the
// nearest view's principal point, as the runtime does.
std::vector<UncertaintyRow> projection_uncertainty(const ChainProblem& p,
                                                   const solve::Covariance& cov, double sid);

// rejection_pattern.cpp. A note when the rejected points (`active` false) cluster towards
// the image edge: at least kEdgeMinRejections of them, and a rejection rate beyond
// kEdgeRadiusFraction of the half-diagonal at least kEdgeRateRatio times the rate inside.
// Empty otherwise. width, height <= 0: the points' extent stands for the image.
constexpr double kEdgeRadiusFraction = 0.7, kEdgeRateRatio = 3.0;
constexpr int kEdgeMinRejections = 10;
std::string edge_rejection_note(const ChainData& d, const std::vector<bool>& active, int width,
                                int height);

// model_build.cpp. The Model the blob records, its view tolerances tol.view_match_*.
// `notes` gets what was assumed (e.g. a pixel pitch from sid / f when the dataset gives none).
Model build_model(ModelKind kind, const ChainProblem& p, const Dataset& data, double sid_main,
                  const std::vector<PerViewCamera>& cams, const Tolerances& tol,
                  std::vector<std::string>* notes);

}  // namespace carm::fit
