// Lattice labelling of a dewarp plate's blob centres: relative lattice indices (i, j) for
// every blob linked to the lattice, from a seed near the centroid outwards. The plate's
// hole at (i, j) is at i a1 + j a2 in the plate frame (a square or hexagonal lattice), so
// the indices are all the dewarp fit needs. docs/detection.md, "Dewarp plate".
//
// Policy, as for the wire board: never a wrong label. A view whose lattice has a
// contradiction (one blob reached with two indices, two blobs claiming one index) is
// refused with the count, not repaired.
#pragma once

#include <Eigen/Core>
#include <climits>
#include <string>
#include <vector>

#include "board/dewarp_plate.hpp"  // LatticeKind, lattice_position

namespace carm::fit {

struct LatticeLabelOptions {
  // A neighbour is accepted within this fraction of the pitch of its predicted position
  // (the prediction carries the local lattice vectors, which the distortion bends slowly).
  double tolerance = 0.3;
  int min_labelled = 60;  // fewer: refused
};

struct LatticeLabels {
  bool ok = false;
  std::string reason;           // why refused ("" when ok)
  std::vector<int> i, j;        // per centre; kUnlabelled when not linked
  int n_labelled = 0;
  int n_contradictions = 0;
  double pitch_px = 0;          // the median nearest-neighbour distance
  Eigen::Vector2d a1 = Eigen::Vector2d::Zero(), a2 = Eigen::Vector2d::Zero();  // at the seed, px
  static constexpr int kUnlabelled = INT_MIN;
};

LatticeLabels label_lattice(const std::vector<Eigen::Vector2d>& centres, LatticeKind kind,
                            const LatticeLabelOptions& opt = LatticeLabelOptions());

}  // namespace carm::fit
