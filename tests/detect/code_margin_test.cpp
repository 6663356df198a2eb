// The dot code's decision by margin (detect/code.hpp): a unique best placement with a
// large margin is accepted whatever its error fraction, anything the code cannot tell
// apart is refused, and no corruption of the reading short of the bound (2/3 of the cells
// that tell the true placement from another misread) gives a wrong label. Truth: the
// board's own code and the window a reading was cut from.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "board/board.hpp"
#include "detect/code.hpp"

using namespace carm::fit;
using namespace carm::fit::detail;

namespace {

// The cells of the code window rows r0.., cols c0.. (h x w), as read on a grid whose
// coordinates start at 0 (identity symmetry) or are transposed.
std::vector<CellBit> window(const CellCode& code, int r0, int c0, int h, int w, bool transpose) {
  std::vector<CellBit> out;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const int bit = code.at(r0 + r, c0 + c) ? 1 : 0;
      out.push_back(transpose ? CellBit{c, r, bit} : CellBit{r, c, bit});
    }
  return out;
}

bool is_truth(const CodePlacement& p, int r0, int c0, bool transpose) {
  return p.symmetry == (transpose ? 4 : 0) && p.T == Eigen::Vector2i(r0, c0);
}

}  // namespace

TEST(CodeMargin, LargeMarginAcceptedAmbiguityRefused) {
  EXPECT_TRUE(code_margin_ok(38, 164, 393));   // issue 11: 9.7 % misread, margin 126
  EXPECT_FALSE(code_margin_ok(38, 77, 393));   // second < 2 best + 2
  EXPECT_TRUE(code_margin_ok(38, 78, 393));
  EXPECT_FALSE(code_margin_ok(60, 200, 393));  // > 15 % of the cells misread: noise
  EXPECT_TRUE(code_margin_ok(0, 2, 16));
  EXPECT_FALSE(code_margin_ok(0, 1, 16));
  EXPECT_FALSE(code_margin_ok(1, 3, 16));
}

TEST(CodeMargin, CleanWindowsAreLabelledRight) {
  const CellCode& code = default_board().code;
  for (bool tr : {false, true})
    for (int r0 : {0, 7, 18})
      for (int c0 : {0, 11, 20}) {
        const CodePlacement p = place_on_code(window(code, r0, c0, 6, 6, tr), code);
        ASSERT_TRUE(p.ok) << p.reason;
        EXPECT_EQ(p.best, 0);
        EXPECT_TRUE(is_truth(p, r0, c0, tr)) << r0 << "," << c0 << " sym " << p.symmetry;
      }
}

// Random misreads at rates up to 45 %: never a wrong label; and the case (about
// 10 % misread on a large view) is labelled.
TEST(CodeMargin, RandomCorruptionNeverMislabels) {
  const CellCode& code = default_board().code;
  std::mt19937 rng(11);
  int accepted_at_10 = 0, trials_at_10 = 0, wrong = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int h = 4 + int(rng() % 17), w = 4 + int(rng() % 17);
    const int r0 = int(rng() % unsigned(code.rows - h + 1));
    const int c0 = int(rng() % unsigned(code.cols - w + 1));
    const bool tr = rng() % 2;
    const double rate = 0.45 * double(trial % 10) / 9.0;
    std::vector<CellBit> cells = window(code, r0, c0, h, w, tr);
    for (CellBit& c : cells)
      if (std::uniform_real_distribution<double>(0, 1)(rng) < rate) c.bit ^= 1;
    const CodePlacement p = place_on_code(cells, code);
    if (p.ok && !is_truth(p, r0, c0, tr)) ++wrong;
    if (trial % 10 == 2 && h * w >= 200) {  // rate 0.10
      ++trials_at_10;
      accepted_at_10 += p.ok;
    }
  }
  EXPECT_EQ(wrong, 0);
  ASSERT_GT(trials_at_10, 5);
  EXPECT_GE(accepted_at_10, trials_at_10 * 3 / 4) << accepted_at_10 << " of " << trials_at_10;
}

// The adversary: the reading is pushed towards the nearest other window (the fewest cells
// differing, D) by misreading just under 2/3 of those D cells. The rule must not take the
// other window.
TEST(CodeMargin, AdversarialCorruptionShortOfTheBoundIsNeverAccepted) {
  const CellCode& code = default_board().code;
  int cases = 0;
  for (int r0 : {3, 9, 15})
    for (int c0 : {2, 10, 17}) {
      const int h = 6, w = 6;
      std::vector<CellBit> truth = window(code, r0, c0, h, w, false);
      // The nearest shifted window.
      int best_d = 1 << 30;
      std::vector<CellBit> nearest;
      for (int r1 = 0; r1 + h <= code.rows; ++r1)
        for (int c1 = 0; c1 + w <= code.cols; ++c1) {
          if (r1 == r0 && c1 == c0) continue;
          std::vector<CellBit> other = window(code, r1, c1, h, w, false);
          int d = 0;
          for (size_t k = 0; k < truth.size(); ++k) d += truth[k].bit != other[k].bit;
          if (d < best_d) best_d = d, nearest = other;
        }
      const int flips = (2 * best_d + 2 + 2) / 3 - 1;  // largest k < (2D + 2) / 3
      std::vector<CellBit> read = truth;
      int done = 0;
      for (size_t k = 0; k < read.size() && done < flips; ++k)
        if (read[k].bit != nearest[k].bit) read[k].bit = nearest[k].bit, ++done;
      const CodePlacement p = place_on_code(read, code);
      EXPECT_TRUE(!p.ok || is_truth(p, r0, c0, false))
          << "window " << r0 << "," << c0 << " D " << best_d << " flips " << flips;
      ++cases;
    }
  EXPECT_EQ(cases, 9);
}
