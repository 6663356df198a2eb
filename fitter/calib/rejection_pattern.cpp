// Rejected points that cluster towards the image edge: the signature of image distortion
// (an uncorrected intensifier), which outlier rejection would otherwise hide by removing the
// points that carry it (issue 12: real ARCADIS images lost their corner points this way).
#include "calib/fit_finish.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace carm::fit {

std::string edge_rejection_note(const ChainData& d, const std::vector<bool>& active, int width,
                                int height) {
  if (d.uv.empty() || active.size() != d.uv.size()) return "";
  // The image centre and half-diagonal: from the image size, else from the points' extent.
  Eigen::Vector2d lo = d.uv[0], hi = d.uv[0];
  for (const Eigen::Vector2d& p : d.uv) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (width > 0 && height > 0) {
    lo = Eigen::Vector2d(0, 0);
    hi = Eigen::Vector2d(width - 1.0, height - 1.0);
  }
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const double half_diag = 0.5 * (hi - lo).norm();
  if (!(half_diag > 0)) return "";
  int n_in = 0, n_out = 0, rej_in = 0, rej_out = 0;
  for (std::size_t i = 0; i < d.uv.size(); ++i) {
    const bool outer = (d.uv[i] - centre).norm() > kEdgeRadiusFraction * half_diag;
    (outer ? n_out : n_in) += 1;
    if (!active[i]) (outer ? rej_out : rej_in) += 1;
  }
  if (rej_in + rej_out < kEdgeMinRejections || n_out == 0 || n_in == 0) return "";
  const double rate_out = double(rej_out) / n_out, rate_in = double(rej_in) / n_in;
  if (rate_out < kEdgeRateRatio * rate_in) return "";
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "the rejected points cluster towards the image edge (%.1f%% of the points beyond "
                "%.0f%% of the half-diagonal, %.1f%% inside): that is image distortion, not "
                "outliers; detect with --dewarp (image intensifier) or check the detector's "
                "correction",
                100 * rate_out, 100 * kEdgeRadiusFraction, 100 * rate_in);
  return buf;
}

}  // namespace carm::fit
