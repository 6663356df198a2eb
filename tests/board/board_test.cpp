// The board description and its dot code. The code's guarantee (docs/board.md) is checked
// exhaustively here by a brute-force comparison written independently of
// check_cell_code (explicit coordinates, no bit patterns).
#include "board/board.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "sim/sim.hpp"

using namespace carm::fit;

namespace {

// Cell (r, c) of an n x n window seen under symmetry s, read back in the window's frame:
// the 8 maps written out as a table, not through square_symmetry.
void sym_cell(int s, int n, int r, int c, int* rr, int* cc) {
  const int m = n - 1;
  switch (s) {
    case 0:
      *rr = r;
      *cc = c;
      break;
    case 1:
      *rr = c;
      *cc = m - r;
      break;
    case 2:
      *rr = m - r;
      *cc = m - c;
      break;
    case 3:
      *rr = m - c;
      *cc = r;
      break;
    case 4:
      *rr = r;
      *cc = m - c;
      break;
    case 5:
      *rr = m - c;
      *cc = m - r;
      break;
    case 6:
      *rr = m - r;
      *cc = c;
      break;
    default:
      *rr = c;
      *cc = r;
      break;
  }
}

// Smallest number of differing cells between window (r1, c1) and window (r2, c2) seen
// under any symmetry, over every pair but a window against itself unchanged.
int brute_min_distance(const CellCode& k, int n) {
  int best = n * n + 1;
  for (int r1 = 0; r1 + n <= k.rows; ++r1)
    for (int c1 = 0; c1 + n <= k.cols; ++c1)
      for (int r2 = 0; r2 + n <= k.rows; ++r2)
        for (int c2 = 0; c2 + n <= k.cols; ++c2)
          for (int s = 0; s < 8; ++s) {
            if (r1 == r2 && c1 == c2 && s == 0) continue;
            int d = 0;
            for (int r = 0; r < n && d < best; ++r)
              for (int c = 0; c < n; ++c) {
                int rr, cc;
                sym_cell(s, n, r, c, &rr, &cc);
                d += k.at(r1 + r, c1 + c) != k.at(r2 + rr, c2 + cc);
              }
            best = std::min(best, d);
          }
  return best;
}

}  // namespace

TEST(CellCode, SymmetryTableMatchesTheLibrary) {
  // The library's maps are the 8 distinct symmetries (a group: all different on a 4x4).
  for (int s = 0; s < 8; ++s)
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        int a, b;
        square_symmetry(s, 4, r, c, &a, &b);
        // Same set of 8 maps; the library's index order may differ, so look it up.
        bool found = false;
        for (int t = 0; t < 8 && !found; ++t) {
          bool all = true;
          for (int r2 = 0; r2 < 4; ++r2)
            for (int c2 = 0; c2 < 4; ++c2) {
              int x, y, u, v;
              square_symmetry(s, 4, r2, c2, &x, &y);
              sym_cell(t, 4, r2, c2, &u, &v);
              all = all && x == u && y == v;
            }
          found = all;
        }
        ASSERT_TRUE(found) << "symmetry " << s;
      }
}

TEST(CellCode, DefaultBoardGuaranteeHoldsExhaustively) {
  const Board b = default_board();
  ASSERT_EQ(b.code.rows, 26);
  ASSERT_EQ(b.code.cols, 26);
  // Every 4x4 window unique under all 8 symmetries; every 5x5 window 3 cells apart.
  EXPECT_GE(brute_min_distance(b.code, 4), 1);
  EXPECT_GE(brute_min_distance(b.code, 5), 3);
  EXPECT_GE(check_cell_code(b.code, 4).min_distance, 1);
  EXPECT_GE(check_cell_code(b.code, 5).min_distance, 3);
}

TEST(CellCode, DefaultCodeIsTheRecordedSearchResult) {
  // Provenance: the table in board.cpp is what the documented search gives for its seed.
  const Board b = default_board();
  CellCode k;
  ASSERT_TRUE(search_cell_code(26, 26, {{4, 1}, {5, 3}}, std::uint32_t(b.code_seed), 3000000, &k));
  EXPECT_EQ(k.bits, b.code.bits);
}

TEST(CellCode, CheckerFindsARepeat) {
  CellCode k = default_board().code;
  // Copy window (0,0) rotated by 180 degrees onto (10,10): the check must see distance 0.
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) k.bits[size_t(10 + 3 - r) * 26 + 10 + 3 - c] = k.at(r, c);
  EXPECT_EQ(check_cell_code(k, 4).min_distance, 0);
  EXPECT_EQ(brute_min_distance(k, 4), 0);
}

TEST(CellCode, SearchIsSeededAndMeetsItsRequirements) {
  CellCode a, b;
  ASSERT_TRUE(search_cell_code(12, 12, {{4, 1}, {5, 2}}, 7, 200000, &a));
  ASSERT_TRUE(search_cell_code(12, 12, {{4, 1}, {5, 2}}, 7, 200000, &b));
  EXPECT_EQ(a.bits, b.bits);
  EXPECT_GE(brute_min_distance(a, 4), 1);
  EXPECT_GE(brute_min_distance(a, 5), 2);
}

TEST(Board, DefaultIsThePapersBoardWithTheSimulatorsIds) {
  const Board b = default_board();
  EXPECT_EQ(b.grid.rows, 27);
  EXPECT_EQ(b.grid.cols, 27);
  EXPECT_EQ(b.points.size(), 729u);
  const auto sim = paper_board();  // tools/sim's ids: 27 row + col, centred, Z = 0
  ASSERT_EQ(sim.size(), b.points.size());
  for (const auto& [id, X] : sim) {
    auto it = b.points.find(id);
    ASSERT_NE(it, b.points.end()) << id;
    EXPECT_LT((it->second - X).norm(), 1e-12) << id;
  }
  EXPECT_EQ(b.wires.size(), 54u);
  for (const BoardWire& w : b.wires) {
    EXPECT_DOUBLE_EQ((w.b - w.a).norm(), 260.0);
    EXPECT_DOUBLE_EQ(w.width_mm, 1.0);
  }
  int big = 0, small = 0, ones = 0;
  for (const BoardDot& d : b.dots) (d.diameter_mm == 3.0 ? big : small)++;
  for (auto bit : b.code.bits) ones += bit;
  EXPECT_EQ(big, 1);
  EXPECT_EQ(small, ones);
}

TEST(Board, JsonRoundTripAndErrors) {
  const Board b = default_board();
  const std::string p = testing::TempDir() + "carm_board_rt.json";
  write_board(b, p);
  const Board c = read_board(p);
  EXPECT_EQ(c.code.bits, b.code.bits);
  EXPECT_EQ(c.points, b.points);
  EXPECT_EQ(c.dots.size(), b.dots.size());
  EXPECT_EQ(board_to_json(c), board_to_json(b));
  std::remove(p.c_str());
  // A code dot removed from the dot list no longer matches the code: refused, named.
  std::string text = board_to_json(b);
  Board broken = b;
  broken.dots.pop_back();
  try {
    board_from_json(board_to_json(broken), "x.json");
    FAIL();
  } catch (const BoardError& e) {
    EXPECT_NE(std::string(e.what()).find("x.json: code cell"), std::string::npos) << e.what();
  }
  text.replace(text.find("\"pitch_mm\""), 10, "\"pitch_xx\"");
  try {
    board_from_json(text, "y.json");
    FAIL();
  } catch (const BoardError& e) {
    EXPECT_NE(std::string(e.what()).find("grid.pitch_mm"), std::string::npos) << e.what();
  }
}

TEST(Board, SvgDrawsEveryWireAndDot) {
  const Board b = default_board();
  const std::string s = board_svg(b);
  size_t lines = 0, circles = 0;
  for (size_t at = 0; (at = s.find("<line ", at)) != std::string::npos; ++at) ++lines;
  for (size_t at = 0; (at = s.find("<circle ", at)) != std::string::npos; ++at) ++circles;
  EXPECT_EQ(lines, b.wires.size());
  EXPECT_EQ(circles, b.dots.size());
  EXPECT_NE(s.find("viewBox=\"-143 -143 286 286\""), std::string::npos);
}

namespace {

// The board's JSON with the first value of `key` replaced by the text `value`.
std::string with_value(std::string text, const std::string& key, const std::string& value) {
  const size_t k = text.find("\"" + key + "\"");
  EXPECT_NE(k, std::string::npos) << key;
  size_t v = text.find(':', k) + 1;
  while (text[v] == ' ' || text[v] == '\t') ++v;
  size_t e = v;
  while (e < text.size() && text[e] != ',' && text[e] != '\n' && text[e] != '}') ++e;
  return text.replace(v, e - v, value);
}

std::string board_refusal(const std::string& text) {
  try {
    board_from_json(text, "b.json");
  } catch (const BoardError& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace

// cJSON alone took trailing text, a second object and a repeated key (keeping the first),
// and answered NaN with "not valid JSON" and no field.
TEST(Board, StrictJsonIsRefusedByField) {
  const std::string good = board_to_json(default_board());
  ASSERT_EQ(board_refusal(good), "accepted");
  struct Case {
    std::string text;
    const char* expect;
  };
  std::string twice = good;
  twice.insert(twice.find("\"pitch_mm\""), "\"pitch_mm\": 0.01, ");
  const Case cases[] = {
      {good + "garbage", "top level"},
      {good + good, "top level"},
      {with_value(good, "pitch_mm", "NaN"), "grid.pitch_mm"},
      {with_value(good, "width_mm", "-0266"), "width_mm"},
      {twice, "grid.pitch_mm"},
  };
  for (const Case& c : cases) {
    const std::string e = board_refusal(c.text);
    EXPECT_EQ(e.rfind("b.json: ", 0), 0u) << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
  }
}

// A board written in metres (every length / 1000) and degenerate boards are refused by the
// field at fault, not accepted to fail later as "check the sign and units of the beta angles".
TEST(Board, MetresAndDegenerateGeometryAreRefusedByField) {
  Board m = default_board();
  m.width_mm = m.height_mm = 0.266;
  m.grid.pitch_mm = 0.01;
  m.grid.origin_mm = Eigen::Vector2d(-0.13, -0.13);
  m.code_dot_diameter_mm = 0.001;
  derive_regular_board(&m, 0.001, 0.003);
  std::string e = board_refusal(board_to_json(m));
  EXPECT_NE(e.find("b.json: grid.pitch_mm: 0.01 mm is below 1 mm: the board looks given in metres"),
            std::string::npos)
      << e;
  const std::string good = board_to_json(default_board());
  struct Case {
    std::string text;
    const char* expect;
  };
  Board zero_wire = default_board();
  zero_wire.wires[3].b = zero_wire.wires[3].a;
  Board fat_wire = default_board();
  fat_wire.wires[0].width_mm = 12;
  std::string no_wires = good;
  const size_t w = no_wires.find("\"wires\""), d = no_wires.find("\"dots\"");
  no_wires.replace(w, d - w, "\"wires\": 7, ");
  const Case cases[] = {
      {with_value(good, "width_mm", "100"), "b.json: width_mm: 100 mm does not hold the crossings"},
      {with_value(good, "rows", "27.5"), "b.json: grid.rows: "},
      {with_value(good, "pitch_mm", "0"), "b.json: grid.pitch_mm: 0 mm is outside [1, 200] mm"},
      {board_to_json(zero_wire), "b.json: wires[3]: a and b are one point"},
      {board_to_json(fat_wire), "b.json: wires[0].width_mm: 12 mm must be above 0 and below"},
      {no_wires, "b.json: wires: must be an array"},
  };
  for (const Case& c : cases) {
    e = board_refusal(c.text);
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
  }
  // A measured Z (wires stacked: 0.5 mm off the plane) is kept, as docs/board.md says; a Z
  // beyond the pitch is not a planar board.
  Board z = default_board();
  for (auto& [id, X] : z.points) X.z() = 0.5;
  EXPECT_EQ(board_refusal(board_to_json(z)), "accepted");
  z.points.begin()->second.z() = 50;
  EXPECT_NE(board_refusal(board_to_json(z)).find("b.json: points: id 0 is missing or is not at"),
            std::string::npos)
      << board_refusal(board_to_json(z));
}
