// What the detector read-out and the recorded angles must agree with, judged from the views
// before the fit (docs/usage.md, "Mirrored read-outs" and "Angles that are wrong"):
//   - a 3-D phantom tells a mirrored image from a proper one: the 3 x 4 camera (DLT) that
//     maps its points in front of the source to the image has det(P[:, :3]) > 0 for a
//     proper camera (u right, v down, z forward) and < 0 for a mirrored read-out. A planar
//     board cannot tell the two apart (a mirrored board image is the board seen from its
//     other side), so it is not judged.
//   - views with the same read-out (setup, alpha, beta, SID) image the standing phantom
//     the same way: points that disagree by more than a few pixels mean missing or wrong
//     angles (a run exported with the angle tags empty, or views paired with the wrong
//     angles).
#pragma once

#include <string>
#include <vector>

#include "dataset/dataset.hpp"
#include "dataset/tolerances.hpp"

namespace carm::fit {

// Thresholds (docs/usage.md): a view is judged for mirroring when it sees >= 8 phantom
// points whose smallest principal spread is >= kMinDepthSpreadRatio of the largest (so the
// DLT, and the sign of its determinant, are determined) and the DLT fits them within
// kMaxDltRmsPx (beyond that the points are too distorted or mislabelled to judge).
constexpr int kMinDltPoints = 8;
constexpr double kMinDepthSpreadRatio = 0.1;
constexpr double kMaxDltRmsPx = 5.0;
// Two views with the same read-out may disagree by the detection noise, the sag between
// two passes and the motion that the same-angle tolerance allows (f * tolerance, added).
constexpr double kSameReadoutSlackPx = 3.0;

// The per-view judgement of the read-out's orientation.
struct ReadoutOrientation {
  std::vector<int> proper, mirrored;  // indices into data.views of the judged views
  int not_judged = 0;                 // too few points, too flat a view or a poor DLT
};
ReadoutOrientation judge_readout_orientation(const Dataset& data, const std::vector<int>& views);

// Throws ImplausibleInputError (init/input_checks.hpp) when the judged views are mirrored,
// or when some are mirrored and others not, saying what it means and what to do; with
// `as_notes` the finding goes to `notes` instead. Returns a one-line summary of the figures
// ("read-out: 24 of 24 views judged, proper"; "read-out: planar phantom, not judged").
std::string check_readout_orientation(const Dataset& data, const std::vector<int>& views,
                                      bool as_notes, std::vector<std::string>* notes);

// Views of `views` with the same read-out (the same setup; alpha, beta within
// tol.same_angle_deg; SID within tol.same_sid_mm) whose shared points differ by a median
// above kSameReadoutSlackPx + f_px * (their angle difference, rad) are refused (or noted)
// naming the worst pair and the likely cause, unless those pairs hold most of the views
// (then the angles are wrong as a whole, which check_angles_against_poses names). `f_px`
// is the focal length in pixels (0 = unknown: only kSameReadoutSlackPx). Returns a
// one-line summary.
std::string check_same_readout_views(const Dataset& data, const std::vector<int>& views,
                                     double f_px, bool as_notes, std::vector<std::string>* notes,
                                     const Tolerances& tol = {});

}  // namespace carm::fit
