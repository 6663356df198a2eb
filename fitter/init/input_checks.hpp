// Input the initialisation cannot use, named before Zhang's method meets it, and the
// physics the per-view poses of Zhang's method must agree with (docs/model.md, "Input
// checks"). Degenerate input (a phantom or view without spread) would otherwise surface
// as a misleading failure far downstream; implausible input (angles in radians, swapped
// axes, a wrong SID, a phantom in the wrong units) as a fit that converges to nonsense.
#pragma once

#include <string>
#include <vector>

#include "dataset/dataset.hpp"
#include "dataset/tolerances.hpp"
#include "init/initialize.hpp"
#include "model/model.hpp"

namespace carm::fit {

// A physics check of initialize() failed: the data contradicts the C-arm it claims to be.
// An InitError, so existing handlers still catch it; calibrate() reports its message
// without the "cannot find a starting point" prefix.
struct ImplausibleInputError : InitError {
  using InitError::InitError;
};

// Throws ImplausibleInputError(msg); with `as_notes` (FitOptions::accept_poor_fit) appends
// "accepted by --accept-poor-fit: msg" to `notes` instead.
void refuse_or_note(const std::string& msg, bool as_notes, std::vector<std::string>* notes);

// "views[3] (alpha 10.00 deg, beta -20.00 deg, SID 1000.0 mm, image v03.png)": how every
// message names a view, by its JSON path in the dataset file (the image only when the
// dataset gives one).
std::string describe_view(const Dataset& data, int view);
// The same prefixed by "FILE: " when the dataset was read from a file: the form of a note
// that stands alone (a skipped view), where no error line names the file.
std::string describe_view_in_file(const Dataset& data, int view);

// Empty when the phantom can calibrate; otherwise why not (fewer than 4 points, a
// non-finite or absurd coordinate, all points coincident or on one line).
std::string degenerate_phantom_reason(const Dataset& data);

// The image points of view `view` whose id the phantom defines, with their phantom points
// (uv[i] images X[i]), in the view's order.
void view_correspondences(const Dataset& data, int view, std::vector<Eigen::Vector2d>* uv,
                          std::vector<Vec3>* X);

// Empty when view `view` can give a pose; otherwise why not: its image points coincide
// (all on one pixel) or lie on one line, or the phantom points it sees lie on one line.
// Only points whose id the phantom defines count.
std::string degenerate_view_reason(const Dataset& data, int view);

// Thresholds of the physics checks (docs/model.md, "Input checks", with measured margins).
constexpr double kMinSpreadPx = 1.0;         // minor-axis std of a view's image points
constexpr double kMaxAngleMismatchDeg = 3.0;  // rms, recorded vs imaged relative rotation
constexpr double kMaxFocalSidMismatch = 0.15;  // |f pitch / SID - 1| (|delta| <= 15 % SID)
constexpr double kMinMagnification = 0.9;     // SID / source-to-phantom distance
constexpr double kMaxMagnification = 4.0;

// Per-view poses of Zhang's method (world -> camera) for the views `views` of `data`.
struct PoseSet {
  std::vector<int> views;  // indices into data.views
  std::vector<Mat3> R;
  std::vector<Vec3> t;
  double f_px = 0;  // the common focal length
};

// The three physics checks of docs/model.md on Zhang's poses. Throws ImplausibleInputError
// naming the likeliest cause and the views; when `as_notes`, appends the findings to
// `notes` instead (FitOptions::accept_poor_fit). Each returns a one-line summary of its
// figures for the notes (the margins of docs/model.md were measured from them).
std::string check_angles_against_poses(const Dataset& data, const PoseSet& poses, bool as_notes,
                                std::vector<std::string>* notes, const Tolerances& tol = {});
std::string check_magnification(const Dataset& data, const PoseSet& poses, bool as_notes,
                         std::vector<std::string>* notes);
// f pitch ~ SID: the views of `poses` share f_px and are judged (only when the dataset
// gives pixel_spacing_mm) when `extra` is empty; otherwise only `extra`, views at other
// SIDs with their own focal length from the fit, are judged (against the pitch, or without
// one against f_px scaled by the SIDs).
struct ViewFocal {
  int view = 0;
  double f_px = 0;
};
std::string check_focal_against_sid(const Dataset& data, const PoseSet& poses,
                             const std::vector<ViewFocal>& extra, bool as_notes,
                             std::vector<std::string>* notes);

}  // namespace carm::fit
