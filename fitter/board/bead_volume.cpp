#include "board/bead_volume.hpp"

namespace carm::fit {

// Why these positions (a seeded annealing over 18 points, rounded to 0.1 mm):
// - Depth: Z spans -26.9 .. +17.1 mm (principal spreads 15, 48 and 50 mm), so every view's
//   11-DOF camera (and the mirrored read-out check's DLT sign) is determined; the points
//   lie on no plane.
// - No overlaps: for every view direction within 60 degrees of Z (the paper's grid reaches
//   52 degrees off the frontal beam), every two beads stay apart in the image by their two
//   radii plus about 5 mm in the phantom frame (about 17 px at 0.4 mm pixels, magnification
//   1.38): a bead pair nearly stacked in depth must be far apart across, so the depth
//   spread is bought with lateral spread (|dZ| below about 0.6 of the lateral distance).
// - Anchors told by size: 6 mm and 4 mm against 2 mm. The magnification varies by about
//   +-3 % over the depth, far less than the 1.5x and 2x steps between the classes. Both
//   lie within 30 mm of the axis, 59 mm apart and 21 mm apart in depth, so a view that
//   shows the middle of the phantom shows both (a cropped or collimated view keeps them).
// - Field: every bead within 75 mm of the axis, so the whole phantom stays in a 1024 x 0.4 mm
//   detector at every view of the paper's grid.
// - No symmetry: a rotation or mirror image of the set matches no other labelling (the
//   matcher's margin; tests/detect/bead_match3d_test.cpp measures it).
BeadPhantom default_volume_phantom() {
  struct Row {
    double x, y, z, d;
  };
  static const Row kRows[] = {
      {25.4, -8.8, 6.0, 6.0}, {-20.7, 21.1, -14.6, 4.0}, {17.1, 71.8, -19.6, 2.0},
      {11.2, 56.3, -21.1, 2.0}, {-75.0, -1.4, 9.4, 2.0}, {45.0, -59.8, -14.5, 2.0},
      {56.5, 0.7, 13.1, 2.0}, {-70.1, 25.3, 1.8, 2.0}, {-62.5, -40.7, 17.1, 2.0},
      {-9.9, 72.8, -26.9, 2.0}, {8.2, -74.3, -19.5, 2.0}, {-69.8, -27.5, 16.7, 2.0},
      {74.7, -1.4, 13.0, 2.0}, {71.7, 19.5, 9.4, 2.0}, {36.8, 62.9, -15.3, 2.0},
      {23.9, -70.8, -19.5, 2.0}, {-26.0, 70.2, -26.9, 2.0}, {-12.8, 56.0, -26.1, 2.0},
  };
  BeadPhantom ph;
  ph.name = "carm-volume-18";
  ph.layout = BeadLayout::Volume;
  // The beads sit in an acrylic block 240 x 240 x 50 mm (Z -29.9 .. 20.1): its edge stays
  // more than 40 mm from every bead's shadow at 52 degrees of tilt (a sharp slab edge
  // through a bead would spoil its centre).
  ph.material.substrate_thickness_mm = 50;
  ph.material.substrate_width_mm = ph.material.substrate_height_mm = 240;
  ph.material.substrate_z_mm = -4.9;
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
