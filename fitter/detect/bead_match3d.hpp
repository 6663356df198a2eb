// Labelling the blobs of one view of a 3-D bead phantom (BeadLayout::Volume) with bead ids,
// by model-based matching from the anchor beads (docs/detection.md, "3-D bead phantoms").
//
// 1. The anchors are found by size: the image scale (px of blob per mm of bead) is voted
//    for by every blob taken for every anchor; a blob is an anchor's candidate when its
//    diameter is that anchor's at the scale most blobs fit, within `size_tolerance`.
// 2. Hypotheses: the nominal camera of the view (f = SID / pitch, principal point at the
//    image centre, square pixels) and P3P on the two anchors plus one small bead, over every
//    (small blob, small bead) pair; each pose scored by the predicted projections of every
//    bead (MSAC within `hypothesis_gate_px`). The same again with the image mirrored in u
//    (a detector read out mirrored): such a view is labelled and flagged, so the read-out
//    check (fitter/init/readout_checks.hpp) can say so.
// 3. The best hypotheses are refined: one-to-one assignment (mutual nearest) within a gate,
//    a 9-parameter refit (pose, f, principal point), the gate shrunk to `gate_px`, repeated.
// 4. Never a wrong label. Refused, with one line saying why: no anchor pair; no hypothesis
//    with `min_labels` beads; the runner-up labelling (another bead-to-blob assignment)
//    within `min_margin` (or 20 %) inliers of the best; a refit rms above `max_rms_px`. A bead whose
//    prediction comes near another bead's, whose blob has a second blob near it, or whose
//    blob is too large for one bead (a merged pair), or whose blob lies off the refit's
//    prediction by 4.5 robust sigmas (and `outlier_floor_px`) is left unlabelled
//    (`uncertain_ids`); the camera is refitted without them.
//
// The view's angles are not used: where the phantom stands on the table is unknown, so they
// do not predict its pose; the SID and pitch give the scale, and the data the rest.
// Pure function, no state; thread-safe.
#pragma once

#include <string>
#include <vector>

#include "board/beads.hpp"
#include "detect/blob.hpp"
#include "geometry/geometry.hpp"

namespace carm::fit {

// What the view's acquisition says about the camera (docs/model.md's ideal C-arm).
struct BeadViewHint {
  double sid_mm = 0;          // source-to-image distance, mm (> 0)
  double pixel_pitch_mm = 0;  // detector pixel pitch, mm (> 0)
  int width = 0, height = 0;  // image size, px (> 0)
};

struct BeadMatch3dOptions {
  double size_tolerance = 0.2;      // relative, anchor candidates by diameter
  double hypothesis_gate_px = 12;   // scoring a P3P pose from the nominal camera
  double gate_px = 2.0;             // final one-to-one assignment
  double max_rms_px = 1.0;          // refit rms above this: refused
  int min_labels = 8;               // fewer labelled beads: refused
  int min_margin = 3;               // runner-up within this many inliers (or 20 %): refused
  double clear_px = 3.0;            // beads predicted closer than r1 + r2 + clear: uncertain
  double merged_ratio = 1.25;       // blob diameter over its bead's expected one: uncertain
  double outlier_floor_px = 0.5;    // a label off its prediction by more (and 4.5 sigma): uncertain
  double max_focal_change = 0.15;   // refit f more than this far from nominal: hypothesis dropped
  bool try_mirrored = true;         // also the image mirrored in u
  int refine_hypotheses = 24;       // best raw hypotheses refined

  // Throws std::invalid_argument naming the bad field.
  void validate() const;
};

struct BeadLabel {
  int blob = -1;       // index into the blobs given
  int bead_id = -1;    // Bead::id
  double residual_px = 0;  // distance to the refit camera's prediction
};

struct BeadMatch3d {
  bool ok = false;
  std::string reason;               // when refused: one line
  std::vector<BeadLabel> labels;    // ok: one per labelled bead, sorted by bead id
  std::vector<int> uncertain_ids;   // predicted in the image but left unlabelled
  bool mirrored = false;            // labelled with the image mirrored in u
  int inliers = 0;                  // the best labelling's beads within gate_px
  int runner_up = 0;                // the best other labelling's
  int margin = 0;                   // inliers - runner_up
  int hypotheses = 0;               // P3P poses scored
  double rms_px = 0;                // refit rms over the labels
  Mat34 P = Mat34::Zero();          // the refit camera in the image's own pixels
};

// blobs: one view's detections (any order, spurious ones allowed). phantom: layout Volume,
// at least 2 anchors and 6 beads in all (std::invalid_argument otherwise, as for a bad hint).
BeadMatch3d match_beads_3d(const std::vector<Blob>& blobs, const BeadPhantom& phantom,
                           const BeadViewHint& hint, const BeadMatch3dOptions& options = {});

}  // namespace carm::fit
