// One carm view as RTK's ThreeDCircularProjectionGeometry sees it (docs/export.md, "rtk").
//
// RTK 2.7's XML reader takes nine numbers per projection (three angles, SID, SDD, source
// and projection offsets; rtkThreeDCircularProjectionGeometryXMLFileReader.cxx) and checks
// the optional Matrix against them. Nine numbers are exactly a pinhole with square pixels
// and no skew (f, u0, v0 and a pose), which is every view the runtime answers; the pixel
// pitch goes into the projection images' spacing. RTK's matrices map to detector physical
// coordinates (mm) in a frame whose axes (row, column, normal towards the source) are a
// rotation, so with positive SID and SDD its v axis runs opposite to carm's (rows down):
//
//   x_rtk = (u - (W - 1) / 2) * pitch,   y_rtk = -(v - (H - 1) / 2) * pitch
//
// i.e. projection images flipped top to bottom with origin (-(W-1)/2, -(H-1)/2) * pitch,
// or unflipped with direction diag(1, -1) and origin (-(W-1)/2, +(H-1)/2) * pitch.
#pragma once

#include <stdexcept>
#include <string>

namespace carm::exporter {

// A camera that the nine numbers cannot hold (skew, non-square pixels, a degenerate
// rotation); the message says what would be lost.
struct RtkRepresentationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct RtkProjection {
  double gantry_deg = 0, out_of_plane_deg = 0, in_plane_deg = 0;
  double sid_mm = 0, sdd_mm = 0;  // source to isocentre (world origin), source to detector
  double source_offset_x_mm = 0, source_offset_y_mm = 0;
  double projection_offset_x_mm = 0, projection_offset_y_mm = 0;
  double matrix[3][4] = {};  // RTK's matrix rebuilt from the nine numbers, as RTK does
};

// True when K is [[f, 0, u0], [0, f, v0], [0, 0, 1]] to rounding (what RTK holds exactly).
bool has_square_pixels(const double K[3][3]);

// From a runtime pose: K (px; must be [[f, 0, u0], [0, f, v0], [0, 0, 1]]), R (world ->
// camera), source_w (mm), and the detector: width, height (px), pitch (mm). Throws
// RtkRepresentationError naming `where` when K has skew or non-square pixels.
RtkProjection rtk_projection(const double K[3][3], const double R[3][3], const double source_w[3],
                             int width, int height, double pitch_mm, const std::string& where);

// The square-pixel, skew-free camera nearest to K over a width x height image, for a flex
// model's poses (skew, fy != fx) that RTK cannot hold. Keeping the pose and replacing K by
// K' moves every image point, whatever its depth, by the same affine map of the pixel,
// x -> K' K^-1 x. f', u0', v0' minimise the mean squared move over the image (least squares
// on a 17 x 17 lattice of pixels); the largest move is at a corner (the move's length is
// convex in x).
struct SquarePixelCamera {
  double K[3][3] = {};     // [[f', 0, u0'], [0, f', v0'], [0, 0, 1]]
  double max_move_px = 0;  // over the image (its corners)
  double rms_move_px = 0;  // over the lattice
};
SquarePixelCamera nearest_square_pixel_camera(const double K[3][3], int width, int height);

}  // namespace carm::exporter
