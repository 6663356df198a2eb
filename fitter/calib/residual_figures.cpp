// The residual figures of a fit: per view, the rejections, and over all used points.
#include "calib/fit_finish.hpp"

#include <algorithm>
#include <cmath>

namespace carm::fit {

ViewRange view_range(const ChainData& d) {
  ViewRange r{1e300, -1e300, 1e300, -1e300, 1e300, -1e300};
  for (const ChainView& v : d.views) {
    r.alpha_min = std::min(r.alpha_min, v.alpha_deg);
    r.alpha_max = std::max(r.alpha_max, v.alpha_deg);
    r.beta_min = std::min(r.beta_min, v.beta_deg);
    r.beta_max = std::max(r.beta_max, v.beta_deg);
    r.sid_min = std::min(r.sid_min, v.sid_mm);
    r.sid_max = std::max(r.sid_max, v.sid_mm);
  }
  return r;
}

Mat34 camera_matrix(const PerViewCamera& c) {
  Mat3 K;
  K << c.f, c.skew, c.u0, 0, c.f * (1.0 + c.aspect), c.v0, 0, 0, 1;
  Mat34 P;
  P.leftCols<3>() = K * c.R;
  P.col(3) = K * c.t;
  return P;
}

Mat34 camera_of(const ChainProblem& p, int j) {
  const ChainView& v = p.data().views[j];
  const FlexValues fv = p.flex_values(j);
  const Mat4 T = T_w_cam(p.state().kin, v.alpha_deg, v.beta_deg) * rigid(exp_so3(fv.rot), fv.t);
  const Mat3 R = T.topLeftCorner<3, 3>().transpose();
  Mat34 P;
  const Mat3 K = p.intrinsics(j);
  P.leftCols<3>() = K * R;
  P.col(3) = K * (-R * T.topRightCorner<3, 1>());
  return P;
}

std::vector<Eigen::Vector2d> per_view_residuals(const ChainData& d,
                                                const std::vector<PerViewCamera>& cams) {
  std::vector<Eigen::Vector2d> r(d.X.size(), Eigen::Vector2d::Zero());
  for (std::size_t j = 0; j < d.views.size(); ++j) {
    const Mat34 P = camera_matrix(cams[j]);
    for (int i = d.views[j].begin; i < d.views[j].end; ++i) {
      Eigen::Vector2d uv;
      if (!project(P, d.X[i], &uv)) uv = Eigen::Vector2d(1e6, 1e6);  // behind: gross
      r[i] = uv - d.uv[i];
    }
  }
  return r;
}

double rms_of_active(const std::vector<Eigen::Vector2d>& r, const std::vector<bool>& active) {
  double ss = 0;
  int n = 0;
  for (std::size_t i = 0; i < r.size(); ++i)
    if (active[i]) {
      ss += r[i].squaredNorm();
      ++n;
    }
  return n ? std::sqrt(ss / n) : 0;
}

void residual_figures(const ChainData& d, const std::vector<Eigen::Vector2d>& r,
                      const std::vector<bool>& active, FitResult* res) {
  double s2 = 0, sum = 0, mx = 0;
  int n = 0;
  for (const ChainView& v : d.views) {
    ViewReport vr;
    vr.dataset_index = v.dataset_index;
    vr.alpha_deg = v.alpha_deg;
    vr.beta_deg = v.beta_deg;
    vr.sid_mm = v.sid_mm;
    double vs = 0;
    for (int i = v.begin; i < v.end; ++i) {
      ++vr.n_points;
      const double e = r[i].norm();
      if (!active[i]) {
        ++vr.n_rejected;
        res->rejected.push_back({v.dataset_index, d.point_id[i], e});
        continue;
      }
      vs += e;
      vr.max_px = std::max(vr.max_px, e);
      s2 += e * e;
      sum += e;
      mx = std::max(mx, e);
      ++n;
    }
    const int used = vr.n_points - vr.n_rejected;
    vr.mean_px = used > 0 ? vs / used : 0;
    res->views.push_back(vr);
  }
  res->n_points = n;
  res->rms_px = n ? std::sqrt(s2 / n) : 0;
  res->mean_px = n ? sum / n : 0;
  res->max_px = mx;
}

}  // namespace carm::fit
