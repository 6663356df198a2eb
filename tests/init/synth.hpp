// A tiny in-test generator with known truth: the paper's board (27 x 27 crossings at
// 10 mm) projected through fitter/model's chain T_w_cam and a known K, seeded noise.
// Independent of the code under test (fitter/init); only the chain itself is shared.
#pragma once

#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "dataset/dataset.hpp"
#include "model/model.hpp"

namespace carm::fit::test {

struct SynthCarm {
  Kinematics kin;
  double f_px = 3000.0;
  Eigen::Vector2d pp{515.0, 508.0};
  double pp_wobble_px = 0.0;  // per-view principal point moves by up to this (smoothly)
  int width = 1024, height = 1024;
  double pixel_spacing_mm = 0.4;
};

// A non-ideal C-arm drawn from `seed`: tilted, offset alpha axis, board off the isocentre,
// a tilted detector; roll90 adds a 90 degree detector roll, negative_alpha points a along -y.
SynthCarm make_carm(std::uint64_t seed, bool roll90 = false, bool negative_alpha = false);

using Grid = std::vector<std::pair<double, double>>;  // (alpha, beta) in degrees
Grid paper_grid();  // alpha {-30..30 step 10} x beta {-45,-30,-20,-10,0,10,20,30}

// A 3-D bead phantom: 6 x 6 x 4 beads at 25 mm (125 x 125 x 75 mm), centred on the board's
// place, so its views need no other set-up.
std::map<int, Vec3> bead_volume();

// Projects the phantom (default: the board) for every grid orientation at `sid_mm`; points
// outside the image or behind the source are left out. Gaussian noise of sigma noise_px,
// seeded.
Dataset synth_dataset(const SynthCarm& c, const Grid& grid, double sid_mm, double noise_px,
                      std::uint64_t seed, const std::map<int, Vec3>& phantom = {});

// Plate-on-detector views: the board parallel to the detector, gap_mm in front of it:
// f = k (sid + delta), plate depth d = sid + delta - gap (so eps = delta - gap).
Dataset synth_plate_series(double k, double delta_mm, double gap_mm,
                           const std::vector<double>& sids, double noise_px, std::uint64_t seed);

double angle_deg(const Mat3& A, const Mat3& B);  // angle of A^T B
double angle_deg(const Vec3& a, const Vec3& b);  // angle between directions, signed sense kept

}  // namespace carm::fit::test
