// The fitter's tolerances on read-outs and views: one named value per concept, each with
// its reason. FitOptions::tolerances carries them to every stage (InitOptions too);
// docs/model.md ("Tolerances") lists them. Solver tolerances and the identifiability
// threshold live with the solver (solve/block_lm.hpp, calib/fit_tools.hpp).
#pragma once

#include <stdexcept>
#include <string>

namespace carm::fit {

struct Tolerances {
  // Two SID read-outs this close are one SID ("the views at SID s"). Consoles record the
  // SID to 1 mm (some to 0.1 mm); half of that separates rounding from a move.
  double same_sid_mm = 0.5;
  // Two angle read-outs this close are one angle, and |angle| below it is 0 (the alpha = 0
  // views; an angle too small to show its axis in the axis check). Consoles record angles
  // to 0.1 deg; a quarter degree is above that rounding and far below any real step.
  double same_angle_deg = 0.25;
  // A rotation smaller than this shows its axis only as noise: two views whose betas differ
  // by less give no r and Eac, and an angle whose whole range is smaller "never changes".
  double min_axis_step_deg = 1.0;
  // Points of known id a view needs: a homography has 8 DOF and a pose 6; 8 points leave a
  // margin for a gross outlier in each view.
  int min_points_per_view = 8;
  // A read-out this close (deg, mm) to a calibrated view counts as that view in the model
  // (the runtime's NOT_CALIBRATED_VIEW flag and M1's principal points): the console's
  // repeatability when it returns to a stored position.
  double view_match_deg = 0.5, view_match_mm = 0.5;

  // Throws std::invalid_argument naming the bad field.
  void validate() const {
    auto bad = [](const char* name, const std::string& why) {
      throw std::invalid_argument(std::string("tolerances.") + name + ": " + why);
    };
    auto positive = [&](const char* name, double v, double max) {
      if (!(v > 0) || !(v <= max)) bad(name, "must be in (0, " + std::to_string(max) + "]");
    };
    positive("same_sid_mm", same_sid_mm, 50);
    positive("same_angle_deg", same_angle_deg, 5);
    positive("min_axis_step_deg", min_axis_step_deg, 30);
    positive("view_match_deg", view_match_deg, 30);
    positive("view_match_mm", view_match_mm, 100);
    if (min_points_per_view < 6) bad("min_points_per_view", "must be 6 or more (a pose has 6 DOF)");
    if (same_angle_deg > min_axis_step_deg)
      bad("same_angle_deg", "must not exceed min_axis_step_deg: an angle step that counts as "
                            "one angle cannot also show an axis");
  }
};

}  // namespace carm::fit
