// The bead phantom file (carm-beads): the built-ins, the round trip, and every refusal by
// field, one line "FILE: FIELD: what is wrong".
#include "board/beads.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <unistd.h>

using namespace carm::fit;

namespace {

std::string refusal(const std::string& text) {
  try {
    beads_from_json(text, "p.json");
  } catch (const BoardError& e) {
    return e.what();
  }
  return "accepted";
}

std::string refusal(const BeadPhantom& p) { return refusal(beads_to_json(p)); }

std::string temp_file(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + std::to_string(getpid()) + "_" + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(Beads, BuiltinsValidateAndRoundTrip) {
  for (bool marker : {false, true}) {
    const BeadPhantom p = builtin_sphere_plate(marker);
    ASSERT_EQ(refusal(p), "accepted");
    const BeadPhantom q = beads_from_json(beads_to_json(p), "p.json");
    EXPECT_EQ(q.name, p.name);
    EXPECT_EQ(q.orientation, p.orientation);
    ASSERT_EQ(q.beads.size(), 25u);
    for (size_t i = 0; i < 25; ++i) {
      EXPECT_EQ(q.beads[i].id, p.beads[i].id);
      EXPECT_EQ(q.beads[i].position_mm, p.beads[i].position_mm);
      EXPECT_EQ(q.beads[i].diameter_mm, p.beads[i].diameter_mm);
    }
    EXPECT_EQ(beads_to_json(q), beads_to_json(p));
    int n_markers = 0;
    for (const Bead& b : p.beads) n_markers += is_marker(p, b);
    EXPECT_EQ(n_markers, marker ? 1 : 0);
    EXPECT_EQ(plate_bead_diameter(p), 3.0);
  }
}

TEST(Beads, GridSymmetriesAreTheSquaresAndTheRectangles) {
  EXPECT_EQ(grid_symmetries(5, 5).size(), 8u);
  EXPECT_EQ(grid_symmetries(4, 6).size(), 4u);
  // Each is an orthogonal integer map, the identity first, no two the same.
  const auto s = grid_symmetries(5, 5);
  EXPECT_EQ(s[0], (std::array<int, 4>{1, 0, 0, 1}));
  for (size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(std::abs(s[i][0] * s[i][3] - s[i][1] * s[i][2]), 1);
    for (size_t j = i + 1; j < s.size(); ++j) EXPECT_NE(s[i], s[j]);
  }
}

TEST(Beads, RefusedByField) {
  const BeadPhantom good = builtin_sphere_plate(true);
  struct Case {
    BeadPhantom p;
    const char* expect;
  };
  std::vector<Case> cases;
  auto add = [&](auto edit, const char* expect) {
    BeadPhantom p = good;
    edit(p);
    cases.push_back({p, expect});
  };
  add([](BeadPhantom& p) { p.beads[3].id = 0; }, "p.json: beads[3].id: 0 appears twice");
  add([](BeadPhantom& p) { p.beads[2].diameter_mm = 0.003; },
      "p.json: beads[2].diameter_mm: 0.003 mm is below 0.2 mm: the file looks given in metres");
  add([](BeadPhantom& p) { p.beads[7].position_mm.x() += 3; },
      "p.json: beads[7]: neither on a node (within 0.1 pitch) nor clearly off the grid");
  add([](BeadPhantom& p) { p.beads.erase(p.beads.begin() + 12); },
      "p.json: beads: no bead on node (row 2, col 2)");
  add([](BeadPhantom& p) { p.beads[6].position_mm = p.beads[5].position_mm + Eigen::Vector3d(1, 0, 0); },
      "p.json: beads[6]: overlaps beads[5]");
  add([](BeadPhantom& p) { p.grid.pitch_mm = 0.02; }, "p.json: grid.pitch_mm: 0.02 mm is outside");
  add([](BeadPhantom& p) { p.beads[4].position_mm.z() = 15; }, "p.json: beads[4].z: 15 mm is off the plate's plane");
  add([](BeadPhantom& p) { p.material.substrate_mu_per_mm = -1; },
      "p.json: material.substrate_mu_per_mm: must be a finite number >= 0");
  // Markers that a symmetry maps onto themselves: a corner (the diagonal mirror keeps it)
  // and the centre (every symmetry keeps it).
  add([](BeadPhantom& p) { p.beads[1].diameter_mm = 3, p.beads[0].diameter_mm = 5; },
      "p.json: orientation: the markers look the same after a rotation or mirror of the grid");
  add([](BeadPhantom& p) { p.beads[1].diameter_mm = 3, p.beads[12].diameter_mm = 5; },
      "p.json: orientation: the markers look the same after a rotation or mirror of the grid");
  add([](BeadPhantom& p) { p.beads[1].diameter_mm = 3; },
      "p.json: orientation: \"markers\", but every bead is on a node and of one size");
  add([](BeadPhantom& p) {
        p.orientation = PlateOrientation::Symmetry;
        p.hint = {0, 10};
      },
      "p.json: orientation: x_towards_deg and y_towards_deg are 10 deg apart");
  add([](BeadPhantom& p) {
        p.layout = BeadLayout::Volume;
        p.grid = BeadGrid();
      },
      "p.json: beads: a volume phantom needs at least one anchor bead");
  for (const Case& c : cases) {
    const std::string e = refusal(c.p);
    EXPECT_EQ(e.rfind(c.expect, 0), 0u) << e << "\n  expected: " << c.expect;
    EXPECT_EQ(e.find('\n'), std::string::npos);
  }
  // An off-grid marker (between nodes, off every axis and diagonal) is a good marker.
  BeadPhantom off = builtin_sphere_plate(false);
  off.orientation = PlateOrientation::Markers;
  Bead extra;
  extra.id = 99;
  extra.position_mm = Eigen::Vector3d(-30, -40, 0);  // between nodes (0, 0) and (0, 1)
  off.beads.push_back(extra);
  EXPECT_EQ(refusal(off), "accepted");
}

TEST(Beads, TextRefusedByField) {
  const std::string good = beads_to_json(builtin_sphere_plate(false));
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  EXPECT_EQ(refusal(with("\"carm-beads\"", "\"carm-board\"")), "p.json: format: must be \"carm-beads\"");
  EXPECT_EQ(refusal(with("\"plate\"", "\"flat\"")), "p.json: layout: must be \"plate\" or \"volume\"");
  EXPECT_EQ(refusal(with("\"symmetry\"", "\"guess\"")),
            "p.json: orientation.by: must be \"markers\" or \"symmetry\"");
  EXPECT_EQ(refusal(with("\"rows\":\t5", "\"rows\":\t5.5")).rfind("p.json: grid.rows: ", 0), 0u);
  EXPECT_EQ(refusal(with("\"anchor\":\tfalse", "\"anchor\":\t1")), "p.json: beads[0].anchor: must be true or false");
  EXPECT_EQ(refusal(with("\"x_towards_deg\"", "\"x_toward_deg\"")).rfind("p.json: orientation.x_towards_deg: missing", 0), 0u);
  // Strict JSON: a key given twice is refused with its place, not resolved silently.
  const std::string twice = with("\"layout\"", "\"layout\":\t\"plate\",\n\t\"layout\"");
  EXPECT_NE(refusal(twice).find("layout"), std::string::npos) << refusal(twice);
  EXPECT_NE(refusal(twice).find("twice"), std::string::npos) << refusal(twice);
}

TEST(Beads, ReadPhantomDispatchesOnTheFormat) {
  const std::string beads = temp_file("plate.json", beads_to_json(builtin_sphere_plate(true)));
  const std::string board = temp_file("board.json", board_to_json(default_board()));
  const std::string other = temp_file("other.json", "{\"format\": \"carm-dataset\", \"version\": 1}");
  const Phantom a = read_phantom(beads);
  ASSERT_TRUE(std::holds_alternative<BeadPhantom>(a));
  EXPECT_EQ(std::get<BeadPhantom>(a).name, "sphere-plate-5x5-20mm-marker");
  const Phantom b = read_phantom(board);
  ASSERT_TRUE(std::holds_alternative<Board>(b));
  EXPECT_EQ(std::get<Board>(b).points.size(), 729u);
  try {
    read_phantom(other);
    ADD_FAILURE() << "a dataset was read as a phantom";
  } catch (const BoardError& e) {
    EXPECT_EQ(std::string(e.what()), other + ": format: must be \"carm-board\" (a wire board) or "
                                             "\"carm-beads\" (a bead phantom)");
  }
  for (const std::string& p : {beads, board, other}) std::remove(p.c_str());
}
