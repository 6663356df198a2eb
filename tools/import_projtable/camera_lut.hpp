// The lookup-table baseline of the real-gantry benchmark (issue 8): the calibrated views'
// own cameras, normalised, interpolated linearly in the primary angle between the two
// neighbouring calibrated views. No model: what a console's table of matrices gives.
#pragma once

#include "geometry/geometry.hpp"
#include "model/model.hpp"
#include "truth/truth.hpp"

#include <stdexcept>
#include <utility>
#include <vector>

namespace carm::fit {

// P / |P(2, 0:3)|, with the sign that puts `in_front` (world mm) at positive depth: any two
// cameras of one C-arm then have one scale (the depth row is a unit vector, so w is the
// depth in mm) and one sign, and their entries may be averaged. Throws
// std::invalid_argument for a P whose depth row is zero.
Mat34 normalised_camera(const Mat34& P, const Vec3& in_front);

// Cameras at primary angles, linearly interpolated: at alpha between entries a0 < a1,
// (1 - w) P0 + w P1 with w = (alpha - a0) / (a1 - a0), of the normalised cameras; beyond the
// ends the end segment continues (linear extrapolation); one entry answers itself. The
// secondary angle is not a key: the table serves one rotational sweep.
class CameraLut {
 public:
  // entries: (alpha deg, P) in any order; throws std::invalid_argument when empty or two
  // entries share an alpha.
  CameraLut(std::vector<std::pair<double, Mat34>> entries, const Vec3& in_front);
  Mat34 at(double alpha_deg) const;  // normalised (scale of normalised_camera)
  std::size_t size() const { return alpha_.size(); }

 private:
  std::vector<double> alpha_;  // ascending
  std::vector<Mat34> P_;
};

// fitter/truth's lattice metric for cameras given as matrices: per view
// truth_error_px(P_true[i], P_fit[i], lattice), summarised as model_truth_error does (mean of
// the views' means, the worst view's mean, the largest point error). The three lists are
// parallel; throws std::invalid_argument when they are not.
TruthSummary matrices_truth_error(const std::vector<ViewKey>& at, const std::vector<Mat34>& P_true,
                                  const std::vector<Mat34>& P_fit, const std::vector<Vec3>& lattice);

}  // namespace carm::fit
