#include "board/cell_code.hpp"

#include <algorithm>
#include <memory>
#include <random>

namespace carm::fit {

void square_symmetry(int sym, int n, int r, int c, int* ro, int* co) {
  if (sym >= 4) c = n - 1 - c;           // mirror first
  for (int k = 0; k < (sym & 3); ++k) {  // then rotate by 90 degrees k times
    const int t = r;
    r = c;
    c = n - 1 - t;
  }
  *ro = r;
  *co = c;
}

namespace {

// The n x n window at (r0, c0) seen under symmetry `sym`, as a bit pattern (bit r*n + c).
std::uint32_t window_pattern(const CellCode& k, int n, int r0, int c0, int sym) {
  std::uint32_t p = 0;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      int rr = 0, cc = 0;
      square_symmetry(sym, n, r, c, &rr, &cc);
      if (k.at(r0 + r, c0 + c)) p |= 1u << (rr * n + cc);
    }
  return p;
}

// Book-keeping of one requirement during the search: how many images hold each pattern,
// so the conflicts of an image are a few table look-ups.
struct Level {
  int n = 4, d = 1, wr = 0, wc = 0, nb = 0;
  std::vector<std::uint16_t> count;
  std::vector<std::uint32_t> pats;
  std::vector<int> touched;

  void init(const CellCode& k) {
    wr = k.rows - n + 1;
    wc = k.cols - n + 1;
    nb = n * n;
    count.assign(std::size_t(1) << nb, 0);
    pats.resize(std::size_t(wr) * wc * 8);
    for (int w = 0; w < wr * wc; ++w)
      for (int s = 0; s < 8; ++s)
        ++count[pats[std::size_t(w) * 8 + s] = window_pattern(k, n, w / wc, w % wc, s)];
  }
  int conflicts(std::uint32_t p) const {  // other images closer than d, itself excluded
    int c = count[p];
    if (d >= 2)
      for (int a = 0; a < nb; ++a) c += count[p ^ (1u << a)];
    if (d >= 3)
      for (int a = 0; a < nb; ++a)
        for (int b = a + 1; b < nb; ++b) c += count[p ^ (1u << a) ^ (1u << b)];
    return c - 1;
  }
  long long total() const {
    long long c = 0;
    for (std::uint32_t p : pats) c += conflicts(p);
    return c;
  }
  void touch(int r, int c) {
    touched.clear();
    for (int r0 = std::max(0, r - n + 1); r0 <= std::min(wr - 1, r); ++r0)
      for (int c0 = std::max(0, c - n + 1); c0 <= std::min(wc - 1, c); ++c0)
        touched.push_back(r0 * wc + c0);
  }
  long long local() const {
    long long c = 0;
    for (int w : touched)
      for (int s = 0; s < 8; ++s) c += conflicts(pats[std::size_t(w) * 8 + s]);
    return c;
  }
  void remove_touched() {
    for (int w : touched)
      for (int s = 0; s < 8; ++s) --count[pats[std::size_t(w) * 8 + s]];
  }
  void add_touched(const CellCode& k) {
    for (int w : touched)
      for (int s = 0; s < 8; ++s)
        ++count[pats[std::size_t(w) * 8 + s] = window_pattern(k, n, w / wc, w % wc, s)];
  }
  int window_in_conflict(std::mt19937& rng) const {
    for (int t = 0; t < 100; ++t) {
      const int w = int(rng() % unsigned(wr * wc));
      for (int s = 0; s < 8; ++s)
        if (conflicts(pats[std::size_t(w) * 8 + s]) > 0) return w;
    }
    return -1;
  }
};

}  // namespace

CodeCheck check_cell_code(const CellCode& k, int n) {
  CodeCheck out;
  out.min_distance = n * n + 1;
  const int wr = k.rows - n + 1, wc = k.cols - n + 1;
  std::vector<std::uint32_t> pats(std::size_t(wr) * wc * 8);
  for (int r = 0; r < wr; ++r)
    for (int c = 0; c < wc; ++c)
      for (int s = 0; s < 8; ++s)
        pats[(std::size_t(r) * wc + c) * 8 + s] = window_pattern(k, n, r, c, s);
  // Window i as it is against every image of every window: covers all pairs of images,
  // since (i, g) vs (j, h) is (i, id) vs (j, g^-1 h) seen through g.
  for (int i = 0; i < wr * wc; ++i) {
    const std::uint32_t a = pats[std::size_t(i) * 8];
    for (int j = 0; j < wr * wc; ++j)
      for (int s = 0; s < 8; ++s) {
        if (i == j && s == 0) continue;
        ++out.pairs_checked;
        const int d = __builtin_popcount(a ^ pats[std::size_t(j) * 8 + s]);
        if (d < out.min_distance) {
          out.min_distance = d;
          out.r1 = i / wc;
          out.c1 = i % wc;
          out.r2 = j / wc;
          out.c2 = j % wc;
          out.sym = s;
        }
      }
  }
  return out;
}

bool search_cell_code(int rows, int cols, const std::vector<WindowRequirement>& req,
                      std::uint32_t seed, long long max_flips, CellCode* out) {
  if (req.empty()) return false;
  for (const WindowRequirement& q : req)
    if (q.side < 2 || q.side > 5 || q.side > rows || q.side > cols || q.min_distance < 1 ||
        q.min_distance > 3)
      return false;
  std::mt19937 rng(seed);
  CellCode k;
  k.rows = rows;
  k.cols = cols;
  k.bits.resize(std::size_t(rows) * cols);
  for (auto& b : k.bits) b = std::uint8_t(rng() & 1u);
  std::vector<std::unique_ptr<Level>> lv;
  for (const WindowRequirement& q : req) {
    lv.push_back(std::make_unique<Level>());
    lv.back()->n = q.side;
    lv.back()->d = q.min_distance;
    lv.back()->init(k);
  }
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (long long it = 0; it < max_flips; ++it) {
    int w = -1;
    std::size_t li = rng() % lv.size();
    for (std::size_t t = 0; t < lv.size() && w < 0; ++t, li = (li + 1) % lv.size())
      w = lv[li]->window_in_conflict(rng);
    if (w < 0) {
      long long all = 0;
      for (auto& l : lv) all += l->total();
      if (all == 0) break;
      continue;
    }
    li = (li + lv.size() - 1) % lv.size();
    const Level& L = *lv[li];
    const int r = w / L.wc + int(rng() % unsigned(L.n)), c = w % L.wc + int(rng() % unsigned(L.n));
    long long before = 0, after = 0;
    for (auto& l : lv) {
      l->touch(r, c);
      before += l->local();
      l->remove_touched();
    }
    k.bits[std::size_t(r) * cols + c] ^= 1u;
    for (auto& l : lv) {
      l->add_touched(k);
      after += l->local();
    }
    if (after > before && unit(rng) >= 0.03) {  // undo most uphill steps
      for (auto& l : lv) l->remove_touched();
      k.bits[std::size_t(r) * cols + c] ^= 1u;
      for (auto& l : lv) l->add_touched(k);
    }
  }
  for (const WindowRequirement& q : req)
    if (check_cell_code(k, q.side).min_distance < q.min_distance) return false;
  *out = k;
  return true;
}

}  // namespace carm::fit
