// Predict and refine: board points the ring test did not find, recovered from their
// labelled neighbours. The outer ring of a board whose wires end on the outer wires has
// T-junctions (one wire passes, the other ends) and L-junctions at the corners, which the
// ring test (both arms of both wires) never accepts; interior crossings lost to noise, a
// dot or clutter are missed the same way. Internal to carm_detect (docs/detection.md).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "board/board.hpp"
#include "detect/crossings.hpp"
#include "detect/detect.hpp"

namespace carm::fit::detail {

// Limits of the acceptance rule (a recovered point must never carry a wrong label).
struct RecoverOptions {
  int window = 2;               // labelled points within this many grid steps predict a point
  int min_neighbours = 5;       // ... and at least this many of them (and 2 rows, 2 columns)
  double max_local_h_px = 0.5;  // rms of the local homography on its own points
  double max_shift_px = 1.0;    // refined vs predicted position (or 0.3 wire widths if more)
  double max_rms_factor = 3;    // line-fit rms vs the median of the labelled points ...
  double min_rms_px = 0.15;     // ... but never tighter than this
  int passes = 4;               // recovered points predict further points (holes, corners)
};

// For every board point not in `labelled` (ids of `board`; A, T: the label's grid frame,
// board (row, col) = A (gi, gj) + T) with enough labelled neighbours: the position
// predicted by a homography of the neighbours (board X, Y -> image), refined by two line
// fits with arms only where the board has wire (board.wires), kept only if the fit is
// clean, dark enough on every arm and lands within max_shift_px of the prediction.
// Returns the recovered points (not in `labelled`), each id once.
std::vector<DetectedPoint> recover_points(const WireImage& c, const Board& board,
                                          const std::vector<DetectedPoint>& labelled,
                                          const Eigen::Matrix2i& A, const Eigen::Vector2i& T,
                                          const RecoverOptions& opt = RecoverOptions());

}  // namespace carm::fit::detail
