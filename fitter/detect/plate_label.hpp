// Labelling a bead plate (board/beads.hpp, layout "plate") from the blobs of one view
// (blobs.hpp): the grid from neighbour structure, its placement on the plate from the
// markers or from the stated symmetry and hint. docs/detection.md, "Plate labelling".
//
// Policy, as for the wire board: never a wrong label. Every placement of the seen grid on
// the plate (the 8 rotations and mirrors of the square lattice times every translation
// that keeps it on the plate) is tried; the view is labelled only when exactly one fits,
// and refused with the reason otherwise (markers out of view, a marker whose size is
// neither clearly large nor clearly normal, a hint within 10 degrees of the 45-degree
// limit, a symmetric plate not wholly in view, a grid that contradicts itself).
#pragma once

#include <string>
#include <vector>

#include "board/beads.hpp"
#include "detect/blob.hpp"

namespace carm::fit {

struct PlateLabelOptions {
  // A blob is a grid neighbour when it lies within this fraction of the local grid step of
  // where the step predicts it (perspective and distortion bend the grid slowly).
  double link_tolerance = 0.3;
  // Labelled points farther than this fraction of the grid step from one plate -> image
  // homography make the view contradictory: refused. (Generous: an image intensifier
  // bends the grid by several px.)
  double max_homography_step = 0.15;
  // A blob's size class is ambiguous when its diameter ratio lies within this fraction of
  // the threshold between the normal and the marker size: the view is refused.
  double size_margin = 0.12;
  // Symmetric plates: the seen axis must lie within 45 - this of the hint (degrees).
  double hint_margin_deg = 10;
  int min_points = 6;  // fewer labelled beads: refused
  // Throws std::invalid_argument naming the bad option.
  void validate() const;
};

struct PlateLabel {
  int id = -1;       // the bead's id
  int blob = -1;     // index into the blobs given
  int row = 0, col = 0;  // the plate node (off-grid markers: -1, -1)
};

struct PlateLabelling {
  bool ok = false;
  std::string reason;              // why the view was refused ("" when ok)
  std::vector<PlateLabel> labels;  // ok: every labelled blob
  int n_grid = 0;                  // blobs linked into the grid
  int n_off_grid = 0;              // blobs off the grid's nodes but inside it (marker candidates)
  int n_markers_seen = 0;          // blobs taken for markers
  int placements = 0;              // placements of the plate that fit what was seen
  int symmetry = 0;                // index into grid_symmetries(8 of the square) of the one taken
  double grid_step_px = 0;         // median link length
  double homography_rms_px = 0;    // labelled blobs vs one plate (X, Y) -> image homography
  double homography_max_px = 0;
};

// `plate` must be a validated plate (validate_beads). Throws std::invalid_argument for a
// volume phantom or bad options.
PlateLabelling label_plate(const std::vector<Blob>& blobs, const BeadPhantom& plate,
                           const PlateLabelOptions& opt);

}  // namespace carm::fit
