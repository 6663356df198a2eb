// Initial values for the non-ideal model, from the data alone (MODEL.md "Fitting" 1-3):
// Zhang's method with constant intrinsics, then r, Eac, E0 from the alpha = 0 views
// (10)-(15), then the alpha axis (a, p) from all views (16)-(21).
#pragma once

#include "dataset/dataset.hpp"
#include "model/model.hpp"

#include <string>
#include <vector>

namespace carm::fit {

struct InitOptions {
  double beta_zero_tol_deg = 0.25;   // |alpha| below this counts as an alpha = 0 view
  bool verbose = false;
};

struct InitResult {
  Kinematics kin;     // r, a, p (p_y = 0 where the axis meets the ref x-z plane), Eac, E0
  double f_px = 0;    // the common focal length of Zhang's method
  std::vector<int> views;                // indices into Dataset::views that were used
  std::vector<Eigen::Vector2d> pp;       // principal point of each used view
  std::vector<Mat3> view_R;              // Zhang's per-view extrinsics, world -> camera
  std::vector<Vec3> view_t;
  double zhang_rms_px = 0;               // reprojection RMS of the per-view solution
  std::vector<std::string> notes;        // what was held, what could not be estimated
};

struct InitError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Uses the views whose setup is Motion and whose SID equals `sid_mm` within 0.5 mm
// (all motion views when sid_mm <= 0). Throws InitError with a reason when the design
// cannot give a starting point.
InitResult initialize(const Dataset& data, double sid_mm, const InitOptions& opt = {});

}  // namespace carm::fit
