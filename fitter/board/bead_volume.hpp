// The project's default 3-D bead phantom (BeadLayout::Volume): 16 small beads and 2 large
// anchor beads of different sizes at measured-style positions, as the real phantom
// (issue 12, item 1). docs/detection.md, "3-D bead phantoms", gives the design's figures.
#pragma once

#include "board/beads.hpp"

namespace carm::fit {

// Ids 0 and 1 are the anchors (6 mm and 4 mm), ids 2..17 the small beads (2 mm), all
// steel; positions in mm in the phantom frame, centred near its origin, Z along the beam of
// a frontal view when the phantom lies as tools/sim places a board.
BeadPhantom default_volume_phantom();

}  // namespace carm::fit
