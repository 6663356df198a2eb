// The plate-on-detector series (MODEL.md (28)-(31)): one similarity per view, its scale
// m = sqrt(h11^2 + h12^2) = f / d, and the linear least squares of
// k sid - m eps + c = m sid in (k, eps, c), delta = c / k.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "init/initialize.hpp"

namespace carm::fit {

FocalLaw estimate_focal_law(const Dataset& data, const Tolerances& tol) {
  FocalLaw law;
  std::vector<double> sids;
  for (std::size_t j = 0; j < data.views.size(); ++j) {
    const DatasetView& v = data.views[j];
    if (v.setup != Setup::PlateOnDetector) continue;
    const std::string where = "estimate_focal_law: plate view " + std::to_string(j);
    if (v.points.size() < 4)
      throw InitError(where + " has " + std::to_string(v.points.size()) +
                      " points; a homography needs at least 4");
    if (!(v.sid_mm > 0)) throw InitError(where + " has no SID");
    struct Pt {
      double x, y;
    };
    std::vector<Pt> src, dst;
    for (const ImagePoint& p : v.points) {
      const auto it = data.phantom.find(p.id);
      if (it == data.phantom.end())
        throw InitError(where + " names control point " + std::to_string(p.id) +
                        ", which the phantom does not define");
      if (std::fabs(it->second.z()) > 1e-6)
        throw InitError(where + ": the plate's control points must lie in Z = 0");
      src.push_back({it->second.x(), it->second.y()});
      dst.push_back({p.u, p.v});
    }
    // The plate is parallel to the detector, so the map is the similarity (28)-(29):
    // u = a X - b Y + t1, v = b X + a Y + t2, m = sqrt(a^2 + b^2) = sqrt(h11^2 + h12^2).
    // Linear least squares about the centroids (exact on exact data, unlike an iterative
    // homography fit whose stopping tolerance (31) would amplify).
    Eigen::Vector2d cs = Eigen::Vector2d::Zero(), cd = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < src.size(); ++i) {
      cs += Eigen::Vector2d(src[i].x, src[i].y);
      cd += Eigen::Vector2d(dst[i].x, dst[i].y);
    }
    cs /= double(src.size());
    cd /= double(src.size());
    double sa = 0, sb = 0, s2 = 0;
    for (std::size_t i = 0; i < src.size(); ++i) {
      const double X = src[i].x - cs.x(), Y = src[i].y - cs.y();
      const double u = dst[i].x - cd.x(), w = dst[i].y - cd.y();
      sa += X * u + Y * w;
      sb += X * w - Y * u;
      s2 += X * X + Y * Y;
    }
    if (!(s2 > 0)) throw InitError(where + ": all its plate points coincide");
    const double ha = sa / s2, hb = sb / s2;
    double ss = 0;
    for (std::size_t i = 0; i < src.size(); ++i) {
      const double X = src[i].x - cs.x(), Y = src[i].y - cs.y();
      const double du = ha * X - hb * Y + cd.x() - dst[i].x;
      const double dw = hb * X + ha * Y + cd.y() - dst[i].y;
      ss += du * du + dw * dw;
    }
    FocalLawView row;
    row.dataset_index = int(j);
    row.sid_mm = v.sid_mm;
    row.m_px_per_mm = std::hypot(ha, hb);
    row.fit_rms_px = std::sqrt(ss / double(src.size()));
    law.views.push_back(row);
    sids.push_back(v.sid_mm);
  }
  std::sort(sids.begin(), sids.end());
  for (std::size_t i = 0; i < sids.size(); ++i)
    if (i == 0 || sids[i] - sids[i - 1] > tol.same_sid_mm) ++law.n_sids;
  if (law.n_sids < 3)
    throw InitError("estimate_focal_law: the plate-on-detector views cover " +
                    std::to_string(law.n_sids) +
                    " distinct SIDs; (31) has 3 unknowns (k, eps, c): take the plate series "
                    "at 3 or more SIDs (6 or more recommended)");

  const int n = int(law.views.size());
  // Columns scaled to order 1 so that the normal equations stay well conditioned.
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const FocalLawView& v = law.views[i];
    A(i, 0) = v.sid_mm;
    A(i, 1) = -v.m_px_per_mm;
    A(i, 2) = 1.0;
    b(i) = v.m_px_per_mm * v.sid_mm;
  }
  const Eigen::Vector3d scale = A.colwise().norm().transpose().cwiseMax(1e-300);
  const Eigen::MatrixXd As = A * scale.cwiseInverse().asDiagonal();
  const Eigen::Vector3d ys = As.colPivHouseholderQr().solve(b);
  const Eigen::Vector3d x = ys.cwiseQuotient(scale);
  law.k_px_per_mm = x(0);
  law.eps_mm = x(1);
  law.c_px = x(2);
  law.delta_mm = x(2) / x(0);

  const Eigen::VectorXd res = A * x - b;
  double ss = 0;
  for (int i = 0; i < n; ++i) {
    law.views[i].residual_px = res(i);
    ss += res(i) * res(i);
  }
  law.rms_residual_px = std::sqrt(ss / n);
  if (n > 3) {
    // Cov = s^2 (A^T A)^-1 with s^2 = RSS / (n - 3); delta = c / k by first-order propagation.
    const Eigen::Matrix3d Ns = As.transpose() * As;
    const Eigen::Matrix3d cov_s = Ns.inverse() * (ss / (n - 3));
    const Eigen::Matrix3d cov =
        scale.cwiseInverse().asDiagonal() * cov_s * scale.cwiseInverse().asDiagonal();
    law.sigma_k = std::sqrt(cov(0, 0));
    law.sigma_eps_mm = std::sqrt(cov(1, 1));
    const Eigen::Vector3d J(-x(2) / (x(0) * x(0)), 0.0, 1.0 / x(0));
    law.sigma_delta_mm = std::sqrt(J.dot(cov * J));
  }
  // m = k (1 + g / (sid + eps)) with g = delta - eps the plate-to-detector gap: eps and delta
  // are seen only through g, and the smaller the gap the worse they are determined.
  if (law.sigma_delta_mm > 2.0)
    law.notes.push_back(
        "delta is poorly determined (1 sigma " + std::to_string(law.sigma_delta_mm) +
        " mm): the plate sits too close to the detector (gap " +
        std::to_string(law.delta_mm - law.eps_mm) +
        " mm) or the SIDs span too little; put a spacer between plate and detector");
  for (const FocalLawView& v : law.views)
    if (v.fit_rms_px > 1.0) {
      law.notes.push_back("plate view " + std::to_string(v.dataset_index) + ": similarity RMS " +
                          std::to_string(v.fit_rms_px) +
                          " px; is the plate parallel to the detector?");
      break;
    }
  return law;
}

double delta_from_focal(const FocalLaw& law, double f_px, double sid_mm, double* sigma_mm) {
  if (!(law.k_px_per_mm > 0)) throw InitError("delta_from_focal: the focal law has no k");
  const double k = law.k_px_per_mm;
  if (sigma_mm) *sigma_mm = f_px / (k * k) * law.sigma_k;
  return f_px / k - sid_mm;
}

}  // namespace carm::fit
