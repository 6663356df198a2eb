// carm-check's computation: a few new views of the board, taken with an installed
// calibration, against that model. The model is fixed; one rigid board pose shared by the
// views is estimated (board_pose.hpp); what is left is the model's error at those views.
#pragma once

#include "board_pose.hpp"
#include "dataset/dataset.hpp"
#include "model_file.hpp"

#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace carm::fit {

enum class Verdict { Pass = 0, Warn = 1, Fail = 2 };
const char* verdict_name(Verdict v);  // "pass", "warn", "fail"

// Limits on the worst view's rms residual. The mm limits (at the isocentre) apply only when
// set (finite); a figure above its warn limit warns, above its fail limit fails.
struct CheckThresholds {
  double warn_px = 1.0, fail_px = 2.0;
  double warn_mm = std::numeric_limits<double>::quiet_NaN();
  double fail_mm = std::numeric_limits<double>::quiet_NaN();
  // Throws std::invalid_argument naming the option (--warn-px ...) for a limit <= 0 or a
  // warn limit above its fail limit.
  void validate() const;
};

struct ViewCheck {
  std::size_t index = 0;  // in the input dataset
  double alpha_deg = 0, beta_deg = 0, sid_mm = 0;
  std::size_t n_points = 0;
  double mean_px = 0, rms_px = 0, max_px = 0;
  double mm_per_px = 0;  // at the isocentre: d(source, isocentre) / f (model_file.hpp)
  double rms_mm = 0;     // rms_px * mm_per_px
  bool outside_domain = false;  // the read-out lies outside the model's calibrated domain
  std::vector<Eigen::Vector2d> residuals;  // observed - model, px, per point
};

struct CheckResult {
  BoardPoseFit board;
  Vec3 isocentre = Vec3::Zero();  // the model's (model_file.hpp), world mm
  std::vector<ViewCheck> views;
  std::size_t n_points = 0;
  double mean_px = 0, rms_px = 0, max_px = 0, rms_mm = 0;  // over every point
  double worst_view_rms_px = 0, worst_view_rms_mm = 0;
  Verdict verdict = Verdict::Pass;
  std::string verdict_reason;       // which figure decided it, against which limit
  std::vector<std::string> notes;   // views left out and why, views outside the domain
};

// The input cannot be checked against this model (no usable view, a read-out the model
// cannot answer): bad input, exit 1. The message names the view.
struct CheckInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Plate-on-detector views and views with fewer than `min_points` points are left out
// (with a note). Needs at least one view left; a single view can only be judged as far as
// 6 pose parameters leave it any residual (say so: `notes`).
CheckResult run_check(const ModelFile& model, const Dataset& data, const CheckThresholds& limits,
                      std::size_t min_points = 6);

}  // namespace carm::fit
