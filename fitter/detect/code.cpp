#include "detect/code.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace carm::fit::detail {

namespace {

// The 8 symmetries as signed permutations of (gi, gj).
Eigen::Matrix2i symmetry_matrix(int s) {
  Eigen::Matrix2i A;
  if (s < 4)
    A << 1, 0, 0, 1;
  else
    A << 0, 1, 1, 0;
  const int sg[4][2] = {{1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
  A.row(0) *= sg[s & 3][0];
  A.row(1) *= sg[s & 3][1];
  return A;
}

struct Cell {
  int gi, gj;
  double dark;
  double spread;  // darkness range just outside a dot's reach
  double level;   // divides both (1, or the cell's intensity in an image of quanta)
  int bit = -1;   // -1 unknown
};

}  // namespace

bool code_margin_ok(int best, int second, int n) {
  return second >= 2 * best + 2 && best <= int(kMaxMisreadFraction * double(n));
}

CodePlacement place_on_code(const std::vector<CellBit>& cells, const CellCode& code) {
  CodePlacement out;
  // Every placement of the read cells on the board's code: 8 symmetries x offsets.
  const int CR = code.rows, CC = code.cols;
  int best = 1 << 30, second = 1 << 30, best_s = -1;
  Eigen::Vector2i best_T(0, 0);
  for (int s = 0; s < 8; ++s) {
    const Eigen::Matrix2i A = symmetry_matrix(s);
    // Cell centre p = (gi + .5, gj + .5) -> board cell = A p - .5 + T; in doubled units.
    std::vector<Eigen::Vector2i> q;
    int rmin = 1 << 30, rmax = -(1 << 30), cmin = 1 << 30, cmax = -(1 << 30);
    for (const CellBit& cl : cells) {
      const Eigen::Vector2i p2(2 * cl.gi + 1, 2 * cl.gj + 1);
      const Eigen::Vector2i a2 = A * p2;  // odd
      const Eigen::Vector2i base((a2.x() - 1) / 2, (a2.y() - 1) / 2);
      q.push_back(base);
      rmin = std::min(rmin, base.x());
      rmax = std::max(rmax, base.x());
      cmin = std::min(cmin, base.y());
      cmax = std::max(cmax, base.y());
    }
    for (int tr = -rmin; tr + rmax < CR; ++tr)
      for (int tc = -cmin; tc + cmax < CC; ++tc) {
        int e = 0;
        for (size_t k = 0; k < cells.size() && e < second; ++k)
          e += int(code.at(q[k].x() + tr, q[k].y() + tc)) != cells[k].bit;
        if (e < best) {
          second = best;
          best = e;
          best_s = s;
          best_T = Eigen::Vector2i(tr, tc);
        } else if (e < second)
          second = e;
      }
  }
  out.best = best;
  out.second = second;
  if (best_s < 0) {
    out.reason = "the seen cells span more than the board";
    return out;
  }
  if (!code_margin_ok(best, second, int(cells.size()))) {
    out.reason = "dot code ambiguous: best placement " + std::to_string(best) +
                 " mismatches, next " + std::to_string(second) + " over " +
                 std::to_string(cells.size()) + " cells";
    return out;
  }
  out.ok = true;
  out.symmetry = best_s;
  out.T = best_T;
  return out;
}

CodeLabel label_from_code(const WireImage& c, const std::vector<Node>& nodes,
                          const std::vector<int>& grid, const Board& board, int min_cells) {
  CodeLabel out;
  std::map<std::pair<int, int>, int> at;
  for (int i : grid) at[{nodes[size_t(i)].gi, nodes[size_t(i)].gj}] = i;
  // Cells with four corners: darkness at the projective centre vs the cell's background.
  std::vector<Cell> cells;
  for (const auto& [key, i] : at) {
    auto c01 = at.find({key.first, key.second + 1}), c10 = at.find({key.first + 1, key.second}),
         c11 = at.find({key.first + 1, key.second + 1});
    if (c01 == at.end() || c10 == at.end() || c11 == at.end()) continue;
    const Eigen::Vector2d p00 = nodes[size_t(i)].x, p11 = nodes[size_t(c11->second)].x;
    const Eigen::Vector2d p01 = nodes[size_t(c01->second)].x, p10 = nodes[size_t(c10->second)].x;
    Eigen::Vector2d ctr;
    if (!intersect(p00, (p11 - p00).normalized(), p01, (p10 - p01).normalized(), &ctr)) continue;
    const double size = std::min((p11 - p00).norm(), (p10 - p01).norm());
    const double rd = std::max(1.0, 0.4 * c.w);
    double dsum = 0, dn = 0;
    for (double dy = -rd; dy <= rd + 1e-9; dy += 0.5)
      for (double dx = -rd; dx <= rd + 1e-9; dx += 0.5)
        if (dx * dx + dy * dy <= rd * rd) {
          dsum += sample(c.flat, ctr.x() + dx, ctr.y() + dy);
          dn += 1;
        }
    std::vector<double> bg;
    const double rb = std::max(2.5 * c.w, 0.2 * size);
    for (int k = 0; k < 24; ++k) {
      const double t = 2 * kPi * k / 24;
      bg.push_back(sample(c.flat, ctr.x() + rb * std::cos(t), ctr.y() + rb * std::sin(t)));
    }
    // A dot is small and round: just outside it the cell is background all round. A bar
    // (a catheter, a rail) through the centre is dark along its length there.
    double vmin = 1e30, vmax = -1e30;
    for (int k = 0; k < 12; ++k) {
      const double t = 2 * kPi * k / 12, r = std::max(2.5 * rd, 1.7 * c.w);
      const double v = sample(c.flat, ctr.x() + r * std::cos(t), ctr.y() + r * std::sin(t));
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    // In an image of transmitted quanta a dot's darkness scales with what lies in front of
    // it (anatomy, the table): read it relative to the cell's own level.
    double level = 1;
    if (c.quanta) {
      std::vector<double> lv;
      for (int k = 0; k < 24; k += 2) {
        const double t = 2 * kPi * k / 24;
        lv.push_back(sample(c.g, ctr.x() + rb * std::cos(t), ctr.y() + rb * std::sin(t)));
      }
      level = median(lv);
      if (!(level > 0)) continue;
    }
    cells.push_back(
        {key.first, key.second, (median(bg) - dsum / dn) / level, (vmax - vmin) / level, level});
  }
  out.n_cells_seen = int(cells.size());
  if (int(cells.size()) < min_cells) {
    out.reason = "too few complete cells to read the dot code (" + std::to_string(cells.size()) +
                 " < " + std::to_string(min_cells) + ")";
    return out;
  }
  // Two classes of cell darkness (dot / no dot): split by 2-means, then leave the cells
  // near the split unknown. Cells whose surround varies by half the dot contrast have
  // clutter through them: they are left out, and the split is made again without them.
  std::vector<double> levels;
  for (const Cell& cl : cells) levels.push_back(cl.level);
  const double noise = c.sig_g / median(levels);  // in the units of `dark`
  double lo = 0, hi = 0, thr = 0;
  std::vector<char> disturbed(cells.size(), 0);
  for (int round = 0; round < 2; ++round) {
    std::vector<double> dv;
    for (size_t k = 0; k < cells.size(); ++k)
      if (!disturbed[k]) dv.push_back(cells[k].dark);
    if (int(dv.size()) < min_cells) {
      out.reason = "too few cells free of clutter to read the dot code (" +
                   std::to_string(dv.size()) + " < " + std::to_string(min_cells) + ")";
      return out;
    }
    std::sort(dv.begin(), dv.end());
    lo = dv.front();
    hi = dv.back();
    thr = 0.5 * (lo + hi);
    for (int it = 0; it < 30; ++it) {
      double s0 = 0, n0 = 0, s1s = 0, n1 = 0;
      for (double d : dv) (d < thr ? (s0 += d, n0 += 1) : (s1s += d, n1 += 1));
      if (n0 == 0 || n1 == 0) break;
      lo = s0 / n0;
      hi = s1s / n1;
      thr = 0.5 * (lo + hi);
    }
    if (round == 0) {
      size_t n_disturbed = 0;
      for (size_t k = 0; k < cells.size(); ++k) {
        disturbed[k] = cells[k].spread > std::max(6 * noise, 0.5 * (hi - lo));
        n_disturbed += size_t(disturbed[k]);
      }
      // Clutter crosses a minority of cells. When most "are disturbed", the wires are too
      // wide for the cells to have a clean surround and the test says nothing.
      if (2 * n_disturbed > cells.size()) std::fill(disturbed.begin(), disturbed.end(), 0);
    }
  }
  const double gap = hi - lo;
  if (!(gap > 6 * noise)) {
    out.reason = "the dots cannot be told from empty cells (contrast gap " + std::to_string(gap) +
                 ", noise " + std::to_string(noise) + ")";
    return out;
  }
  std::vector<Cell> known;
  for (size_t k = 0; k < cells.size(); ++k) {
    Cell& cl = cells[k];
    if (disturbed[k] || std::abs(cl.dark - thr) < 0.2 * gap) continue;
    cl.bit = cl.dark > thr ? 1 : 0;
    known.push_back(cl);
  }
  if (int(known.size()) < min_cells) {
    out.reason = "too few cells read with confidence (" + std::to_string(known.size()) + ")";
    return out;
  }
  std::vector<CellBit> bits;
  for (const Cell& cl : known) bits.push_back({cl.gi, cl.gj, cl.bit});
  const CodePlacement pl = place_on_code(bits, board.code);
  out.errors = pl.best;
  out.second_best = pl.second;
  if (!pl.ok) {
    out.reason = pl.reason;
    return out;
  }
  const int best_s = pl.symmetry;
  const Eigen::Vector2i best_T = pl.T;
  out.symmetry = best_s;
  // Labels: crossing (gi, gj) -> board (row, col) = A (gi, gj) + T, in the same units, since
  // the map sends cell centre p to A p + T = board cell + (.5, .5).
  const Eigen::Matrix2i A = symmetry_matrix(best_s);
  // base = (A p2 - 1) / 2 with p2 = 2g + 1 and board cell = base + T; board crossing = A g + T'.
  // For the cell (0,0) the board corner nearest A's image: derive T' from one cell exactly.
  const Eigen::Vector2i g0(known[0].gi, known[0].gj);
  const Eigen::Vector2i a2 = A * Eigen::Vector2i(2 * g0.x() + 1, 2 * g0.y() + 1);
  const Eigen::Vector2i cell0((a2.x() - 1) / 2 + best_T.x(), (a2.y() - 1) / 2 + best_T.y());
  // Board cell centre (cell0 + .5) = A (g0 + .5) + T'  =>  2 T' = 2 cell0 + 1 - A (2 g0 + 1).
  const Eigen::Vector2i Tp2 = Eigen::Vector2i(2 * cell0.x() + 1, 2 * cell0.y() + 1) - a2;
  const Eigen::Vector2i Tp(Tp2.x() / 2, Tp2.y() / 2);
  out.A = A;
  out.T = Tp;
  out.ok = true;
  return out;
}

}  // namespace carm::fit::detail
