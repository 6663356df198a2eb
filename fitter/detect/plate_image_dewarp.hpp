// The dewarp of one position from its dewarp-plate image: blobs (blobs.hpp) -> lattice
// indices (lattice_label.hpp) -> the polynomial dewarp (plate_dewarp.hpp). carm-detect
// --dewarp-plate runs it per plate image and applies the result to the calibration image of
// the same position (detect.hpp, DetectGeometry::plate_dewarp).
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "board/dewarp_plate.hpp"
#include "detect/blobs.hpp"
#include "detect/lattice_label.hpp"
#include "detect/plate_dewarp.hpp"

namespace carm::fit {

struct PlateImageDewarp {
  bool ok = false;
  std::string reason;  // why refused: no lattice, or the fit's guard ("" when ok)
  BlobDetection blobs;
  LatticeLabels labels;
  PlateDewarpResult fit;
};

// image: one grey frame of the plate. The blob polarity follows the plate's features
// (holes bright, beads dark) unless the image is display-inverted: both are tried.
PlateImageDewarp dewarp_from_plate_image(const cv::Mat& image, const DewarpPlate& plate,
                                         const PlateDewarpOptions& opt = PlateDewarpOptions());

}  // namespace carm::fit
