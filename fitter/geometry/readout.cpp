#include "geometry/readout.hpp"

namespace carm::fit {

const char* const kReadoutChoices = "\"proper\", \"mirrored-u\" or \"mirrored-v\"";

const char* readout_name(Readout r) {
  switch (r) {
    case Readout::MirroredU: return "mirrored-u";
    case Readout::MirroredV: return "mirrored-v";
    case Readout::Proper: break;
  }
  return "proper";
}

bool parse_readout(const std::string& name, Readout* out) {
  for (Readout r : {Readout::Proper, Readout::MirroredU, Readout::MirroredV})
    if (name == readout_name(r)) {
      *out = r;
      return true;
    }
  return false;
}

Mat3 readout_flip(Readout r, int width, int height) {
  Mat3 F = Mat3::Identity();
  if (r == Readout::MirroredU) {
    F(0, 0) = -1.0;
    F(0, 2) = width - 1.0;
  } else if (r == Readout::MirroredV) {
    F(1, 1) = -1.0;
    F(1, 2) = height - 1.0;
  }
  return F;
}

Eigen::Vector2d flip_pixel(Readout r, int width, int height, const Eigen::Vector2d& uv) {
  if (r == Readout::MirroredU) return {width - 1.0 - uv.x(), uv.y()};
  if (r == Readout::MirroredV) return {uv.x(), height - 1.0 - uv.y()};
  return uv;
}

}  // namespace carm::fit
