// Initial values for the non-ideal model, from the data alone (MODEL.md "Fitting" 1-3):
// Zhang's method with constant intrinsics, then r, Eac, E0 from the alpha = 0 views
// (10)-(15), then the alpha axis (a, p) from all views (16)-(21). No truth is used.
//
// Generalisation of the paper: (12) holds for ANY two views that share alpha (the alpha
// rotation cancels in T_i^-1 T_j), so r and Eac use the beta pairs of every alpha group,
// not only of alpha = 0. E0 comes from the alpha = 0 views (or, when there are none, from
// the group nearest alpha = 0, with the alpha rotation of that group removed afterwards).
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "dataset/dataset.hpp"
#include "dataset/tolerances.hpp"
#include "model/model.hpp"

namespace carm::fit {

struct InitOptions {
  // Read-out tolerances (dataset/tolerances.hpp): same_angle_deg groups the alphas and
  // finds alpha = 0; min_axis_step_deg drops beta pairs too close for r and Eac;
  // same_sid_mm picks the views at the SID; min_points_per_view.
  Tolerances tolerances;
  // r used when no pair of views with distinct beta exists; <= 0: 0.75 * SID.
  double r_hold_mm = 0.0;
  // Zhang's bundle adjustment: iteration cap and relative cost change (or OpenCV's EPS).
  int zhang_max_iterations = 30;
  double zhang_eps = 1e-10;
  // false: carm's block-sparse solver (fitter/init/zhang.cpp, ~40 ms for 56 views);
  // true: cv::calibrateCamera (same model, ~4 s for 56 views: dense normal equations).
  bool zhang_opencv = false;
  // Points farther than this many robust sigmas (at least 1 px) from Zhang's first solution
  // are dropped as gross outliers and the solve repeated (fast solver only; <= 0: keep all).
  double zhang_reject_sigmas = 5.0;
  bool verbose = false;  // print the stages and their timings to stderr
  // The physics checks of init/input_checks.hpp on Zhang's poses (angle units and axes,
  // magnification, f pitch ~ SID): off for the bare initialisation, on in calibrate().
  bool physics_checks = false;
  bool physics_as_notes = false;  // report their findings as notes, do not throw
};

struct InitResult {
  Kinematics kin;          // r, a, p (p_y = 0 where the axis meets the ref x-z plane), Eac, E0
  double f_px = 0;         // the common focal length of Zhang's method
  std::vector<int> views;  // indices into Dataset::views that were used
  std::vector<int> skipped_degenerate;  // motion views at this SID skipped as degenerate
  std::vector<Eigen::Vector2d> pp;  // principal point of each used view
  std::vector<Mat3> view_R;         // Zhang's per-view extrinsics, world -> camera
  std::vector<Vec3> view_t;
  double zhang_rms_px = 0;                      // reprojection RMS of the per-view solution
  bool r_held = false;                          // beta never changed: r and Eac held, not estimated
  bool axis_held = false;                       // alpha never changed: a, p held, not estimated
  std::vector<std::string> notes;               // what was held, what could not be estimated
  int zhang_iterations = 0;                     // LM iterations of the fast solver (0 with OpenCV)
  int zhang_rejected = 0;                       // points Zhang's solve dropped as gross outliers
  double seconds_zhang = 0, seconds_total = 0;  // wall-clock time of the stages
};

struct InitError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Uses the views whose setup is Motion and whose SID equals `sid_mm` within
// opt.tolerances.same_sid_mm (all motion views when sid_mm <= 0; then they must share one
// SID, or InitError). Views with fewer than opt.tolerances.min_points_per_view labelled
// points, and degenerate views (points coincident or on one line, init/input_checks.hpp),
// are skipped and named in the notes. A planar phantom must lie
// in Z = 0; a non-planar (or tilted planar) one needs Dataset::pixel_spacing_mm > 0 for
// the intrinsic guess f = SID / pixel spacing. Throws InitError with a reason when the
// design cannot give a starting point (fewer than 3 usable views, unknown ids, ...).
InitResult initialize(const Dataset& data, double sid_mm, const InitOptions& opt = {});

// The focal law f = k (sid + delta) from the plate-on-detector views (MODEL.md (28)-(31)).
struct FocalLawView {
  int dataset_index = 0;
  double sid_mm = 0;
  double m_px_per_mm = 0;  // sqrt(h11^2 + h12^2) of the plate -> image similarity (29)
  double fit_rms_px = 0;   // similarity reprojection RMS of the view
  double residual_px = 0;  // residual of (31): k sid - m eps + c - m sid
};

struct FocalLaw {
  double k_px_per_mm = 0, delta_mm = 0, eps_mm = 0, c_px = 0;  // c = k delta
  double sigma_k = 0, sigma_delta_mm = 0, sigma_eps_mm = 0;    // 1 sigma, n - 3 dof;
                                                               // 0 when n == 3
  double rms_residual_px = 0;
  int n_sids = 0;  // distinct SIDs (Tolerances::same_sid_mm apart)
  std::vector<FocalLawView> views;
  // Warnings: delta poorly determined (it is seen only through the plate-to-detector gap
  // g = delta - eps: m = k (1 + g / (sid + eps))), a plate that is not parallel.
  std::vector<std::string> notes;
};

// delta from the focal length f_px fitted at one SID (e.g. M1's f at sid_cal) and the plate
// series' k: delta = f / k - sid. Far better conditioned than (31)'s own delta when the
// plate lies close to the detector; sigma from sigma_k alone (f taken as exact).
double delta_from_focal(const FocalLaw& law, double f_px, double sid_mm,
                        double* sigma_mm = nullptr);

// Throws InitError when there are fewer than 3 distinct SIDs among the plate views, when a
// plate view has fewer than 4 points, or when the plate is not planar in Z = 0.
FocalLaw estimate_focal_law(const Dataset& data, const Tolerances& tol = {});

}  // namespace carm::fit
