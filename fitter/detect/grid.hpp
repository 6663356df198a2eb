// The grid's topology from the crossings alone: neighbour links along the wires, integer
// grid coordinates by a breadth-first walk, and the largest component whose links agree
// with them. Internal to carm_detect (docs/detection.md step 4).
#pragma once

#include <vector>

#include "detect/crossings.hpp"

namespace carm::fit::detail {

// Links each node to its nearest neighbour along each of its four half-directions; cuts
// links that jump over a missed crossing and keeps mutual links only. w: wire width, px.
void link_nodes(std::vector<Node>* nodes, double w);

// Grid coordinates (gi, gj) and oriented frames by breadth-first search from `start`;
// returns the nodes reached. `contradictions` counts links whose step disagrees with the
// coordinates; `bad` (may be null) gets the nodes involved.
std::vector<int> assign_grid(std::vector<Node>* nodes, int start, int* contradictions,
                             std::vector<int>* bad = nullptr);

// The largest linked component with consistent coordinates: nodes on contradicting links
// are cut loose (a lost point, never a wrong label) for a few rounds. On return
// `contradictions` is what is left; a caller must refuse the view when it is > 0.
std::vector<int> consistent_grid(std::vector<Node>* nodes, int* contradictions);

// The nodes of `grid` that one homography from grid coordinates (gi, gj) to the image
// carries to within `tol` times the median link length (RANSAC). A part of the grid linked
// one cell off across an occluder is consistent in itself but not with the rest: it is
// dropped here, before its cells could confuse the dot code or its labels be shifted.
std::vector<int> drop_off_grid(const std::vector<Node>& nodes, const std::vector<int>& grid,
                               double tol);

}  // namespace carm::fit::detail
