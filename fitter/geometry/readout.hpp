// How a detector is read out: proper (u to the right, v down, MODEL.md) or mirrored in one
// image axis (docs/dataset-format.md, image.readout). A mirrored image is the proper one
// seen through the flip F: u' = (W - 1) - u, or v' = (H - 1) - v (the centre of the top-left
// pixel is (0, 0), so W - 1 is the centre of the last column). F is its own inverse. Both
// flips together are a half turn, which a camera's rotation absorbs: that is "proper".
#pragma once

#include "geometry/geometry.hpp"

#include <string>

namespace carm::fit {

enum class Readout { Proper, MirroredU, MirroredV };

const char* readout_name(Readout r);  // "proper", "mirrored-u", "mirrored-v"
// The names accepted, for messages: "proper", "mirrored-u" or "mirrored-v".
extern const char* const kReadoutChoices;
// False (and *out untouched) for any other name.
bool parse_readout(const std::string& name, Readout* out);

// F as a 3 x 3 homography of pixels for an image of width x height px.
Mat3 readout_flip(Readout r, int width, int height);
// F applied to one pixel (the same map both ways: F = F^-1).
Eigen::Vector2d flip_pixel(Readout r, int width, int height, const Eigen::Vector2d& uv);

}  // namespace carm::fit
