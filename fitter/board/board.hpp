// The calibration phantom: a planar board of wires whose crossings are the control points,
// and dots inside some cells that carry a code (cell_code.hpp) so that a partial, rotated
// or mirrored view can still be labelled. docs/board.md describes the file format and the
// default board (the paper's: 27 x 27 crossings at 10 mm). Units mm; the board plane is
// Z = 0 of the world (phantom) frame.
#pragma once

#include <Eigen/Core>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "board/cell_code.hpp"

namespace carm::fit {

struct BoardWire {
  Eigen::Vector2d a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero();  // ends, mm
  double width_mm = 1.0;  // diameter of the (round) wire
};

struct BoardDot {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double diameter_mm = 1.0;
};

// The crossings form a regular grid: crossing (row, col) lies at
// origin + (col * pitch, row * pitch) and has id = first_id + row * cols + col.
// Cell (r, c) is the square between crossings (r, c) and (r + 1, c + 1).
struct BoardGrid {
  int rows = 27, cols = 27;
  double pitch_mm = 10.0;
  Eigen::Vector2d origin_mm = Eigen::Vector2d(-130.0, -130.0);
  int first_id = 0;
};

// X-ray attenuation for the image simulator: linear coefficients in 1/mm.
struct BoardMaterial {
  double wire_mu_per_mm = 0.16;  // steel at about 60 keV
  double dot_mu_per_mm = 0.16;
  double dot_thickness_mm = 1.0;      // dots are discs this thick (a 1 mm dot: a ball-like blob)
  double substrate_mu_per_mm = 0.04;  // glass-epoxy
  double substrate_thickness_mm = 1.6;
};

struct Board {
  std::string name = "paper-board-27x27-10mm";
  double width_mm = 266.0, height_mm = 266.0;  // outline, centred at the origin
  BoardGrid grid;
  BoardMaterial material;
  std::vector<BoardWire> wires;
  std::vector<BoardDot> dots;             // every dot, the code's and the centre dot
  std::map<int, Eigen::Vector3d> points;  // control points: id -> X, Y, Z (the crossings)
  CellCode code;  // (rows-1) x (cols-1) cells; bit = code dot at the cell centre
  double code_dot_diameter_mm = 1.0;
  int code_seed = 0;  // the search seed the code came from (provenance)

  int id(int row, int col) const { return grid.first_id + row * grid.cols + col; }
  Eigen::Vector2d crossing(int row, int col) const {
    return grid.origin_mm + grid.pitch_mm * Eigen::Vector2d(col, row);
  }
  Eigen::Vector2d cell_centre(int r, int c) const {
    return grid.origin_mm + grid.pitch_mm * Eigen::Vector2d(c + 0.5, r + 0.5);
  }
};

struct BoardError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The paper's board: 266 mm square, 27 x 27 wires of 1 mm at 10 mm pitch (260 mm long),
// crossings centred at the origin (ids as tools/sim's paper_board()), a 3 mm dot on the
// centre crossing, 1 mm code dots at the centres of the cells whose code bit is 1.
Board default_board();

// Rebuilds wires, dots and points from grid + code (the regular board's derived parts).
void derive_regular_board(Board* b, double wire_width_mm, double centre_dot_mm);

// Checks sizes and consistency (code size = cells, points = crossings, a code dot at every
// 1 cell). Throws BoardError naming `source` and the field.
void validate_board(const Board& b, const std::string& source);

std::string board_to_json(const Board& b);
Board board_from_json(const std::string& text, const std::string& source);  // throws BoardError
Board read_board(const std::string& path);                                  // throws BoardError
void write_board(const Board& b, const std::string& path);  // atomic; throws BoardError

// A drawing for manufacture: outline, wires, dots, in mm (1 user unit = 1 mm), with the
// cell indices of the corners written outside the outline.
std::string board_svg(const Board& b);

}  // namespace carm::fit
