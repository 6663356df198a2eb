// carm-detect --dewarp-plate FILE --dewarp-images DIR: which plate image belongs to which
// calibration image (docs/detection.md, "Dewarp plate"). By name first: DIR/NAME for the
// calibration image NAME (an explicit pairing). Otherwise by the geometry tags: the one
// plate image in DIR whose alpha, beta and SID are within the dataset tolerances
// (Tolerances::view_match_deg, view_match_mm) of the calibration image's.
#pragma once

#include <string>
#include <vector>

#include "dataset/tolerances.hpp"
#include "detect/detect.hpp"

namespace carm::fit {

struct PlatePairing {
  std::vector<std::string> plate_images;  // the plate images used, each once
  std::vector<int> plate_of_file;         // per calibration file: index into plate_images
};

// files[i]'s geometry is geos[i] where given (NaN = from the file's tags). Throws
// ImageError naming the calibration file when no plate image, or more than one, matches.
PlatePairing pair_plate_images(const std::vector<std::string>& files,
                               const std::vector<DetectGeometry>& geos, const std::string& dir,
                               const Tolerances& tol = Tolerances());

}  // namespace carm::fit
