// The dot code of the board: one bit per grid cell (dot present / absent). A code is
// chosen so that, for each required window side n, every n x n window of cells under each
// of the 8 symmetries of the square (4 rotations x mirror) differs in at least d cells from
// every other window under every symmetry and from its own 7 other images. A detector that
// sees such a window can name the cells, the board's orientation and its handedness.
// The default board (docs/board.md) asks for n = 4 with d >= 1 (every 4 x 4 patch is
// unique) and n = 5 with d >= 3 (a 5 x 5 patch with one wrong dot is still never taken
// for another patch, two wrong dots are noticed).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace carm::fit {

struct CellCode {
  int rows = 0, cols = 0;          // cells (the crossings are rows+1 x cols+1)
  std::vector<std::uint8_t> bits;  // rows*cols, row-major, 1 = dot in the cell
  bool at(int r, int c) const { return bits[std::size_t(r) * cols + c] != 0; }
};

// The 8 symmetries of a square of side n as maps of cell (r, c) -> (r', c'). Index 0 is the
// identity, 1-3 the rotations by 90, 180, 270 degrees, 4-7 those after a mirror (c -> n-1-c).
void square_symmetry(int sym, int n, int r, int c, int* r_out, int* c_out);

// The smallest Hamming distance between two different (window position, symmetry) images
// of the code's n x n windows, and a pair that reaches it. Exhaustive. 2 <= n <= 5.
struct CodeCheck {
  int min_distance = 0;
  int r1 = 0, c1 = 0, r2 = 0, c2 = 0, sym = 0;  // window 1 vs window 2 under sym
  long long pairs_checked = 0;
};
CodeCheck check_cell_code(const CellCode& code, int n);

struct WindowRequirement {
  int side = 4;          // n, 2..5
  int min_distance = 1;  // d, 1..3
};

// Seeded local search (flip one cell of a window in conflict; keep the flip unless it adds
// conflicts, with a small chance of an uphill step). True and `out` filled when every
// requirement holds (confirmed by check_cell_code) within `max_flips` flips.
bool search_cell_code(int rows, int cols, const std::vector<WindowRequirement>& req,
                      std::uint32_t seed, long long max_flips, CellCode* out);

}  // namespace carm::fit
