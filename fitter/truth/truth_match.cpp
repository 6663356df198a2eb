#include "truth/truth_match.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "util/decimals.hpp"

namespace carm::fit {

namespace {
// Angles compared modulo 360: a reader that unwraps alpha does not change the view.
double angle_diff_deg(double a, double b) {
  const double d = std::fmod(a - b, 360.0);
  return std::fabs(d > 180 ? d - 360 : (d < -180 ? d + 360 : d));
}
std::string key(double a, double b, double s) {
  return "alpha " + decimals(a, 2) + " deg, beta " + decimals(b, 2) + " deg, SID " +
         decimals(s, 1) + " mm";
}
}  // namespace

void check_truth_matches(const Dataset& data, const Truth& truth, const std::string& truth_path) {
  const std::string hint =
      "; pass the truth.json written with this dataset (carm-sim, carm-import-projtable)";
  if (truth.views.size() != data.views.size())
    throw TruthFileError(truth_path + ": views: " + std::to_string(truth.views.size()) +
                         " views, but the dataset " + data.path + " has " +
                         std::to_string(data.views.size()) + ": not this dataset's truth" + hint);
  int n_bad = 0, first = -1;
  double first_med = 0, sum = 0;
  int n_views = 0;
  for (std::size_t j = 0; j < data.views.size(); ++j) {
    const DatasetView& v = data.views[j];
    const TruthView& t = truth.views[j];
    const bool plate = v.setup == Setup::PlateOnDetector;
    if (plate != t.plate_on_detector || angle_diff_deg(v.alpha_deg, t.alpha_deg) > 1e-3 ||
        angle_diff_deg(v.beta_deg, t.beta_deg) > 1e-3 || std::fabs(v.sid_mm - t.sid_mm) > 1e-3)
      throw TruthFileError(truth_path + ": views[" + std::to_string(j) + "]: " +
                           key(t.alpha_deg, t.beta_deg, t.sid_mm) +
                           (t.plate_on_detector ? " (plate)" : "") + ", but the dataset's view " +
                           std::to_string(j) + " is at " + key(v.alpha_deg, v.beta_deg, v.sid_mm) +
                           (plate ? " (plate)" : "") + ": the views do not correspond" + hint);
    std::vector<double> e;
    for (const ImagePoint& p : v.points) {
      const auto it = data.phantom.find(p.id);
      if (it == data.phantom.end()) continue;
      Eigen::Vector2d uv;
      e.push_back(project(t.P, it->second, &uv) ? std::hypot(uv.x() - p.u, uv.y() - p.v) : 1e9);
    }
    if (e.empty()) continue;
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    const double med = e[e.size() / 2];
    sum += std::min(med, 1e6);
    ++n_views;
    if (med > kTruthMismatchPx && n_bad++ == 0) {
      first = int(j);
      first_med = med;
    }
  }
  if (n_bad == 0) return;
  const DatasetView& v = data.views[first];
  throw TruthFileError(truth_path + ": views[" + std::to_string(first) +
                       "].P: projects the dataset's phantom " + decimals(first_med, 1) +
                       " px (median) from the points of view " + std::to_string(first) + " (" +
                       key(v.alpha_deg, v.beta_deg, v.sid_mm) + "), more than " +
                       decimals(kTruthMismatchPx, 0) + " px; " + std::to_string(n_bad) + " of " +
                       std::to_string(n_views) + " views disagree (mean of the view medians " +
                       decimals(sum / std::max(1, n_views), 1) +
                       " px): this truth file is of another C-arm or run" + hint);
}

}  // namespace carm::fit
