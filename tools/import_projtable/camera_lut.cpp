#include "import_projtable/camera_lut.hpp"

#include <algorithm>
#include <string>

namespace carm::fit {

Mat34 normalised_camera(const Mat34& P, const Vec3& in_front) {
  const double s = P.row(2).head<3>().norm();
  if (!(s > 0)) throw std::invalid_argument("normalised_camera: the depth row of P is zero");
  const double depth = P.row(2).head<3>().dot(in_front) + P(2, 3);
  return (depth < 0 ? -1.0 : 1.0) / s * P;
}

CameraLut::CameraLut(std::vector<std::pair<double, Mat34>> entries, const Vec3& in_front) {
  if (entries.empty()) throw std::invalid_argument("CameraLut: no entries");
  std::sort(entries.begin(), entries.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [alpha, P] : entries) {
    if (!alpha_.empty() && !(alpha > alpha_.back()))
      throw std::invalid_argument("CameraLut: two entries at alpha " + std::to_string(alpha) +
                                  " deg (each calibrated angle once)");
    alpha_.push_back(alpha);
    P_.push_back(normalised_camera(P, in_front));
  }
}

Mat34 CameraLut::at(double alpha_deg) const {
  if (alpha_.size() == 1) return P_.front();
  // The segment [i, i + 1] holding alpha, or the end segment beyond either end.
  const auto it = std::upper_bound(alpha_.begin(), alpha_.end(), alpha_deg);
  const std::size_t i = std::clamp<std::size_t>(
      static_cast<std::size_t>(it - alpha_.begin()), 1, alpha_.size() - 1) - 1;
  const double w = (alpha_deg - alpha_[i]) / (alpha_[i + 1] - alpha_[i]);
  return (1 - w) * P_[i] + w * P_[i + 1];
}

TruthSummary matrices_truth_error(const std::vector<ViewKey>& at, const std::vector<Mat34>& P_true,
                                  const std::vector<Mat34>& P_fit, const std::vector<Vec3>& lattice) {
  if (P_true.size() != at.size() || P_fit.size() != at.size())
    throw std::invalid_argument("matrices_truth_error: " + std::to_string(at.size()) + " views, " +
                                std::to_string(P_true.size()) + " true and " +
                                std::to_string(P_fit.size()) + " fitted matrices");
  TruthSummary s;
  for (std::size_t i = 0; i < at.size(); ++i) {
    const TruthError e = truth_error_px(P_true[i], P_fit[i], lattice);
    s.views.push_back({at[i].alpha_deg, at[i].beta_deg, at[i].sid_mm, e.mean_px, e.max_px});
    s.mean_px += e.mean_px;
    s.max_px = std::max(s.max_px, e.max_px);
    s.worst_view_mean_px = std::max(s.worst_view_mean_px, e.mean_px);
  }
  if (!s.views.empty()) s.mean_px /= static_cast<double>(s.views.size());
  return s;
}

}  // namespace carm::fit
