// Images of a dewarp plate (board/dewarp_plate.hpp) mounted on the detector, seen through
// the image intensifier of XrayOptions::intensifier: bright holes in an attenuating plate
// (or dark beads on a sheet). The plate lies on the detector, so its undistorted image is
// a similarity of the plate frame (PlateMount); each output sample (opt.supersample^2 per
// pixel) is mapped back through the intensifier's inverse and tested against the discs.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "board/dewarp_plate.hpp"
#include "xray_sim/xray_sim.hpp"

namespace carm::fit {

// undistorted px = image centre + offset_px + px_per_mm Rot(rotation_rad) xy_mm
struct PlateMount {
  double px_per_mm = 2.5;  // magnification / pixel pitch (0.4 mm pixels, plate on the input face)
  double rotation_rad = 0.03;
  Eigen::Vector2d offset_px = Eigen::Vector2d(3.5, -2.0);
};

Eigen::Vector2d plate_undistorted_px(const PlateMount& m, int width, int height,
                                     const Eigen::Vector2d& xy_mm);

// The truth of a plate image: every hole whose image lies inside the intensifier's field
// by margin_px (everywhere in the image without an intensifier), with its lattice index,
// undistorted and distorted (image) positions.
struct PlateHoleImage {
  int i = 0, j = 0;
  Eigen::Vector2d xy_mm, undistorted_px, image_px;
};
std::vector<PlateHoleImage> plate_hole_images(const DewarpPlate& plate, const PlateMount& mount,
                                              const Intensifier& ii, int width, int height,
                                              double margin_px);

// Comparing a dewarp with this truth: a dewarp returns the undistorted frame only up to
// an affine map (its gauge), so the rms of b - T(a) over the best affine T (least
// squares) is what measures it. T may be null.
double rms_after_affine(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b,
                        Eigen::Matrix<double, 2, 3>* T);

// One image (CV_16U, or CV_8U when bits == 8). Throws std::invalid_argument for bad options.
cv::Mat render_dewarp_plate(const DewarpPlate& plate, const PlateMount& mount,
                            const XrayOptions& opt);

}  // namespace carm::fit
