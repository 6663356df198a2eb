// The dewarp plate file (board/dewarp_plate.hpp): round trip, and each bad field named.
#include "board/dewarp_plate.hpp"

#include <gtest/gtest.h>

#include <string>

using namespace carm::fit;

TEST(DewarpPlateFile, RoundTripsAndNamesBadFields) {
  DewarpPlate p;
  p.name = "hex 6.2";
  p.lattice = LatticeKind::Square;
  const DewarpPlate q = dewarp_plate_from_json(dewarp_plate_to_json(p), "x.json");
  EXPECT_EQ(q.name, p.name);
  EXPECT_EQ(q.lattice, LatticeKind::Square);
  EXPECT_EQ(q.pitch_mm, p.pitch_mm);
  EXPECT_EQ(q.beads, p.beads);
  const std::string ok = dewarp_plate_to_json(DewarpPlate());
  auto error_of = [](const std::string& text) {
    try {
      dewarp_plate_from_json(text, "plate.json");
    } catch (const DewarpPlateError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::string bad = ok;
  bad.replace(bad.find("6.2"), 3, "0.1");
  EXPECT_NE(error_of(bad).find("plate.json: pitch_mm"), std::string::npos) << error_of(bad);
  bad = ok;
  bad.replace(bad.find("\"hexagonal\""), 11, "\"round\"");
  EXPECT_NE(error_of(bad).find("lattice"), std::string::npos);
  bad = ok;
  bad.replace(bad.find("{"), 1, "{\"pitch\": 3, ");
  EXPECT_NE(error_of(bad).find("pitch: unknown key"), std::string::npos) << error_of(bad);
  EXPECT_NE(error_of(ok + "x").find("plate.json"), std::string::npos);  // strict JSON
}
