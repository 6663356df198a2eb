// The dewarp plate: a flat plate with a square or hexagonal lattice of holes (or beads)
// mounted on the detector (the intensifier's input face), imaged at every position
// alongside the calibration phantom so the distortion of that position can be fitted
// (detect/plate_dewarp.hpp). Its file format, "carm-dewarp-plate" version 1, is strict
// JSON like the board's (docs/board.md, "The dewarp plate").
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "board/board.hpp"  // BoardError

namespace carm::fit {

enum class LatticeKind { Square, Hexagonal };

struct DewarpPlate {
  std::string name;
  LatticeKind lattice = LatticeKind::Hexagonal;
  double pitch_mm = 6.2;          // centre-to-centre distance of neighbouring holes
  double hole_diameter_mm = 3.0;  // below the pitch
  double radius_mm = 210;         // holes whose centre is within this radius of the plate's centre
  double thickness_mm = 1.0;      // the plate (holes) or the beads' diameter is hole_diameter_mm
  double mu_per_mm = 0.8;         // linear attenuation of the plate or bead material, 1/mm
  bool beads = false;             // false: holes in a plate (bright); true: beads on a thin sheet (dark)
};

// Errors name the file and the field, as the board's do (board.hpp's BoardError).
using DewarpPlateError = BoardError;

// The plate-frame position (mm) of lattice index (i, j): square a1 = (p, 0), a2 = (0, p);
// hexagonal a1 = (p, 0), a2 = (p / 2, p sqrt(3) / 2). The plate's centre is (0, 0).
Eigen::Vector2d lattice_position(LatticeKind kind, double pitch_mm, int i, int j);

struct PlateHole {
  int i = 0, j = 0;
  Eigen::Vector2d xy_mm = Eigen::Vector2d::Zero();
};
// Every hole of the plate, in (j, i) order.
std::vector<PlateHole> plate_holes(const DewarpPlate& plate);

// Throws DewarpPlateError naming the file and the field ("FILE: pitch_mm: ...").
DewarpPlate read_dewarp_plate(const std::string& path);
DewarpPlate dewarp_plate_from_json(const std::string& text, const std::string& source);
std::string dewarp_plate_to_json(const DewarpPlate& plate);
// Range checks shared by the reader and the writers; throws DewarpPlateError.
void validate_dewarp_plate(const DewarpPlate& plate, const std::string& source);

}  // namespace carm::fit
