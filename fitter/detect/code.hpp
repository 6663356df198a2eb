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

// One read cell: grid coordinates of its first corner and the bit read (1 = a dot).
struct CellBit {
  int gi, gj, bit;
};

struct CodePlacement {
  bool ok = false;
  std::string reason;               // why refused ("" when ok)
  int best = 0, second = 0;         // mismatches of the best and the next placement
  int symmetry = 0;                 // of the best: which of the 8 square symmetries
  Eigen::Vector2i T = Eigen::Vector2i::Zero();  // its offset on the code, in cells
};

// The decision by margin. Let T be the true placement and W the accepted one, D the
// number of read cells on which their code bits differ. The reading misses T on `second`
// cells or more and W on `best`, and D <= best + second. Accepting only second >= 2 best
// + 2 means a wrong label needs at least 2/3 of the D cells that tell T from W misread
// (and D >= the code's distance: >= 3 on any 5 x 5 window, docs/board.md), whatever the
// number of cells; a fixed error fraction would refuse a large view with a few percent
// misread dots and a huge margin (best 38, next 164 of 393). Only a reading that is mostly
// noise is refused by fraction: more than kMaxMisreadFraction of the cells off the best.
constexpr double kMaxMisreadFraction = 0.15;
bool code_margin_ok(int best, int second, int n_cells);

// Every placement of `cells` on `code` (8 symmetries x every offset that keeps them on
// it), scored by mismatches; the best accepted by code_margin_ok.
CodePlacement place_on_code(const std::vector<CellBit>& cells, const CellCode& code);

// Reads the cells whose four corners are in `grid` (indices into `nodes`, coordinates
// assigned) and places them on `board.code`. At least `min_cells` cells must be read.
CodeLabel label_from_code(const WireImage& c, const std::vector<Node>& nodes,
                          const std::vector<int>& grid, const Board& board, int min_cells);

}  // namespace carm::fit::detail
