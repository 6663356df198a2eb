#include "board/bead_volume.hpp"

namespace carm::fit {

// Why these positions (found by a seeded annealing over 18 points, then rounded to 1 mm):
// - Depth: Z spans -24 .. +17 mm (standard deviation 15 mm against 47 mm across), so every
//   view's 11-DOF camera (and the mirrored read-out check's DLT sign) is determined; the
//   points lie on no plane.
// - No overlaps: for every view direction within 60 degrees of Z (the paper's grid reaches
//   52 degrees off the frontal beam), every two beads stay apart in the image by their two
//   radii plus about 5 mm in the phantom frame (about 17 px at 0.4 mm pixels, magnification
//   1.38): a bead pair nearly stacked in depth must be far apart across, so the depth
//   spread is bought with lateral spread (|dZ| below about 0.6 of the lateral distance).
// - Anchors told by size: 6 mm and 4 mm against 2 mm. The magnification varies by about
//   +-3 % over the depth, far less than the 1.5x and 2x steps between the classes.
// - Field: every bead within 75 mm of the axis, so the whole phantom stays in a 1024 x 0.4 mm
//   detector at every view of the paper's grid.
// - No symmetry: a rotation or mirror image of the set matches no other labelling (the
//   matcher's margin; tests/detect/bead_match3d_test.cpp measures it).
BeadPhantom default_volume_phantom() {
  struct Row {
    double x, y, z, d;
  };
  static const Row kRows[] = {
      {-27, 68, 11, 6.0},   {-61, -42, -24, 4.0}, {-19, -22, -17, 2.0}, {28, -70, 13, 2.0},
      {58, 47, -19, 2.0},   {-62, 38, 4, 2.0},    {-75, -7, -13, 2.0},  {-36, -20, -18, 2.0},
      {-20, 40, 8, 2.0},    {-47, -58, -22, 2.0}, {2, 75, 5, 2.0},      {63, 31, -20, 2.0},
      {-46, 58, 11, 2.0},   {39, 39, -16, 2.0},   {46, -58, 17, 2.0},   {40, 22, -17, 2.0},
      {58, -46, 16, 2.0},   {-53, -12, -16, 2.0},
  };
  BeadPhantom ph;
  ph.name = "carm-volume-18";
  ph.layout = BeadLayout::Volume;
  // The beads sit in an acrylic block 170 x 170 x 50 mm (Z -28.5 .. 21.5) that holds them all.
  ph.material.substrate_thickness_mm = 50;
  ph.material.substrate_width_mm = ph.material.substrate_height_mm = 170;
  ph.material.substrate_z_mm = -3.5;
  int id = 0;
  for (const Row& r : kRows) {
    Bead b;
    b.id = id;
    b.position_mm = Eigen::Vector3d(r.x, r.y, r.z);
    b.diameter_mm = r.d;
    b.anchor = id < 2;
    ph.beads.push_back(b);
    ++id;
  }
  return ph;
}

}  // namespace carm::fit
