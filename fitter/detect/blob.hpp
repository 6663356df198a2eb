// One detected blob (a bead, sphere or hole in an X-ray image): the common currency of the
// blob detector and of the labellers of bead plates, 3-D bead phantoms and dewarp plates.
#pragma once

namespace carm::fit {

struct Blob {
  double u = 0, v = 0;       // sub-pixel centre, px (centre of the top-left pixel at (0, 0))
  double diameter_px = 0;    // apparent diameter (FWHM of the profile)
  double contrast = 0;       // peak attenuation contrast, relative to the local background
  double quality = 0;        // centre's estimated standard deviation, px (smaller is better)
};

}  // namespace carm::fit
