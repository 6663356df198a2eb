// Labels from the board's dot code: the darkness of every complete cell of the detected
// grid, its split into dot / no dot, and the one placement of the read cells on the
// board's code (8 symmetries x offsets) that no handful of misread dots could have made.
// Internal to carm_detect (docs/detection.md steps 6 and 7).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "board/board.hpp"
#include "detect/crossings.hpp"

namespace carm::fit::detail {

struct CodeLabel {
  bool ok = false;
  std::string reason;  // why the grid could not be labelled ("" when ok)
  int n_cells_seen = 0;
  int errors = 0, second_best = 0;  // mismatching cells of the best and next placement
  int symmetry = 0;                 // which of the 8 square symmetries
  // Board (row, col) of the crossing at grid (gi, gj) = A (gi, gj) + T.
  Eigen::Matrix2i A = Eigen::Matrix2i::Identity();
  Eigen::Vector2i T = Eigen::Vector2i::Zero();
};

// Reads the cells whose four corners are in `grid` (indices into `nodes`, coordinates
// assigned) and places them on `board.code`. At least `min_cells` cells must be read.
CodeLabel label_from_code(const WireImage& c, const std::vector<Node>& nodes,
                          const std::vector<int>& grid, const Board& board, int min_cells);

}  // namespace carm::fit::detail
