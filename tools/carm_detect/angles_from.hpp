// carm-detect --angles-from: the angles and SID of each image from a dataset that names
// it, with points (carm-xray-sim's dataset.json) or without (an image-only dataset, the
// form carm-fit detects itself).
#pragma once

#include <string>
#include <vector>

namespace carm::fit {

struct ViewAngles {
  std::string image;  // as the dataset names it
  double alpha_deg, beta_deg, sid_mm;  // NaN where an image-only view gives none
};

struct AnglesSource {
  std::vector<ViewAngles> views;
  double pixel_spacing_mm = 0;  // the dataset's "image" pitch, 0 = not given
};

// Throws DatasetError naming the file and what is wrong with it.
AnglesSource read_angles_source(const std::string& path);

}  // namespace carm::fit
