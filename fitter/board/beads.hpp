// Bead phantoms: control points that are the centres of small balls, as opposed to the
// wire board's crossings (board.hpp). Two layouts: a planar plate of spheres on a grid
// (needs orientation markers or a stated symmetry to be labelled) and a 3-D phantom of
// beads at measured positions (labelled from its large anchor beads). docs/board.md,
// "Bead phantoms". Units mm, in the phantom (world) frame.
#pragma once

#include <Eigen/Core>
#include <array>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include "board/board.hpp"

namespace carm::fit {

struct Bead {
  int id = -1;                                          // control-point id
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // centre
  double diameter_mm = 3.0;
  bool anchor = false;  // 3-D phantoms: a large bead labelling starts from
};

enum class BeadLayout { Plate, Volume };

// X-ray attenuation for the image simulator, 1/mm, and the substrate the beads sit in: a
// slab `substrate_thickness_mm` thick about the plane Z = substrate_z_mm, its outline
// width x height centred on the Z axis (0 thickness: none).
struct BeadMaterial {
  double bead_mu_per_mm = 0.16;        // steel at about 60 keV (as the board's wires)
  double substrate_mu_per_mm = 0.023;  // acrylic (PMMA) at about 60 keV
  double substrate_thickness_mm = 10;
  double substrate_width_mm = 110, substrate_height_mm = 110;
  double substrate_z_mm = 0;
};

// Plates: node (row, col) lies at origin + pitch (col, row) in the plane Z = 0.
struct BeadGrid {
  int rows = 0, cols = 0;
  double pitch_mm = 0;
  Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero();
};

// How a plate's labels are fixed: by marker beads (a bead of another size on a node, or a
// bead off the grid), which must break every symmetry of the grid; or by the grid's own
// symmetry and the user's hint of where the plate's axes point in the image.
enum class PlateOrientation { Markers, Symmetry };

// The image directions (degrees from +u towards +v, i.e. clockwise on screen) of the
// plate's +X and +Y axes, each trusted within 45 degrees.
struct PlateHint {
  double x_towards_deg = 0, y_towards_deg = 90;
};

struct BeadPhantom {
  std::string name;
  BeadLayout layout = BeadLayout::Plate;
  std::vector<Bead> beads;
  BeadMaterial material;
  BeadGrid grid;  // plates only
  PlateOrientation orientation = PlateOrientation::Markers;
  PlateHint hint;  // PlateOrientation::Symmetry only
};

// The plate: 25 steel spheres of 3 mm in a 5 x 5 square grid at 20 mm on a 10 mm
// acrylic plate 110 mm square, ids 0..24 = 5 row + col. `marker`: the bead at node
// (0, 1) (id 1) is 5 mm instead, which no rotation or mirror of the grid maps onto itself;
// without it the plate is symmetric and labelled from the hint (+X right, +Y down).
BeadPhantom builtin_sphere_plate(bool marker);

// The control points: id -> bead centre, mm.
std::map<int, Eigen::Vector3d> bead_points(const BeadPhantom& p);

// Plates: the node a bead sits on (within 0.1 pitch), or false for an off-grid bead.
bool plate_node_of(const BeadPhantom& p, const Bead& b, int* row, int* col);
// Plates: the beads' common diameter (most node beads have it); a marker differs from it
// by at least kMarkerSizeRatio, or is off the grid.
double plate_bead_diameter(const BeadPhantom& p);
bool is_marker(const BeadPhantom& p, const Bead& b);
constexpr double kMarkerSizeRatio = 1.25;

// The symmetries of a rows x cols grid as 2 x 2 integer maps of centred grid coordinates
// (row - (rows-1)/2, col - (cols-1)/2): the 8 of the square for a square grid, else the 4
// of the rectangle; the identity first.
std::vector<std::array<int, 4>> grid_symmetries(int rows, int cols);

// Checks the description (sizes, ids, a bead on every node, markers that break every
// symmetry, the hint). Throws BoardError "SOURCE: FIELD: what is wrong".
void validate_beads(const BeadPhantom& p, const std::string& source);

std::string beads_to_json(const BeadPhantom& p);
BeadPhantom beads_from_json(const std::string& text, const std::string& source);  // throws BoardError
BeadPhantom read_beads(const std::string& path);                                  // throws BoardError
void write_beads(const BeadPhantom& p, const std::string& path);  // atomic; throws BoardError

// A phantom file of either format, by its "format" field ("carm-board" or "carm-beads").
using Phantom = std::variant<Board, BeadPhantom>;
Phantom read_phantom(const std::string& path);  // throws BoardError

}  // namespace carm::fit
