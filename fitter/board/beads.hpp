// Bead phantoms: control points that are the centres of small balls, as opposed to the
// wire board's crossings (board.hpp). Two layouts: a planar plate of spheres on a grid
// (needs orientation markers or a stated symmetry to be labelled) and a 3-D phantom of
// beads at measured positions (labelled from its large anchor beads). docs/board.md,
// "Bead phantoms". Units mm, in the phantom (world) frame.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace carm::fit {

struct Bead {
  int id = -1;                                          // control-point id
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // centre
  double diameter_mm = 3.0;
  bool anchor = false;  // 3-D phantoms: a large bead labelling starts from
};

enum class BeadLayout { Plate, Volume };

struct BeadPhantom {
  std::string name;
  BeadLayout layout = BeadLayout::Plate;
  std::vector<Bead> beads;
};

}  // namespace carm::fit
