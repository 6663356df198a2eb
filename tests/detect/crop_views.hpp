// What the detection tests render: 512 x 512 crops of the simulated 1024 x 1024 detector
// at 2 x 2 supersampling, which keeps the suite fast at full resolution.
#pragma once

#include <cstdint>

#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

namespace carm::fit::test {

constexpr int kCropSize = 512;

// P of the crop whose pixel (0, 0) is the detector's (ox, oy).
inline Mat34 crop(const Mat34& P, double ox, double oy) {
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = -ox;
  T(1, 2) = -oy;
  return T * P;
}

// The centre crop: pixel (u, v) of the full detector is (u - 256, v - 256) there.
inline Mat34 centre_crop(const Mat34& P) {
  return crop(P, 256, 256);
}

inline XrayOptions crop_options(std::uint64_t seed) {
  XrayOptions o;
  o.width = o.height = kCropSize;
  o.supersample = 2;
  o.seed = seed;
  return o;
}

}  // namespace carm::fit::test
