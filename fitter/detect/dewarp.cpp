#include "detect/dewarp.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "geometry/geometry.hpp"  // kPi
#include "util/decimals.hpp"

namespace carm::fit {

namespace {

// Rotation by theta applied to v.
Eigen::Vector2d rot(double theta, const Eigen::Vector2d& v) {
  const double c = std::cos(theta), s = std::sin(theta);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

// dD/dp at the undistorted point p.
Eigen::Matrix2d distort_jacobian(const Distortion& d, const Eigen::Vector2d& p) {
  const Eigen::Vector2d v(p.x() - d.cx, p.y() - d.cy);
  const double S2 = d.scale * d.scale, t = v.squaredNorm() / S2;
  const double f = 1 + d.k1 * t + d.k2 * t * t, df = d.k1 + 2 * d.k2 * t;
  const double th = d.s * t, c = std::cos(th), sn = std::sin(th);
  Eigen::Matrix2d R;
  R << c, -sn, sn, c;
  const Eigen::Vector2d Rv = R * v, RJv = R * Eigen::Vector2d(-v.y(), v.x());
  return f * R + (df * Rv + f * d.s * RJv) * (2.0 / S2) * v.transpose();
}

// Normalised coordinates keep the LM well scaled: image points about the image centre in
// units of `scale`, board points about their mean in units of their spread.
struct Frame {
  Eigen::Vector2d c0;
  double s = 1;
  Eigen::Vector2d to(const Eigen::Vector2d& p) const { return (p - c0) / s; }
  Eigen::Vector2d from(const Eigen::Vector2d& q) const { return c0 + q * s; }
};

constexpr int kParams = 13;  // h00..h21 (h22 = 1), cx, cy, k1, k2, s (normalised units)
// A weak pull of the centre towards the image centre: a 100 px shift costs 0.01 px^2, so it
// matters only when the data cannot place the centre (no distortion at all).
constexpr double kCentrePrior = 1e-3;

using Params = Eigen::Matrix<double, kParams, 1>;

Eigen::Vector2d model(const Params& x, const Eigen::Vector2d& b) {
  const double w = x[6] * b.x() + x[7] * b.y() + 1.0;
  const Eigen::Vector2d u((x[0] * b.x() + x[1] * b.y() + x[2]) / w,
                          (x[3] * b.x() + x[4] * b.y() + x[5]) / w);
  const Eigen::Vector2d v = u - Eigen::Vector2d(x[8], x[9]);
  const double t = v.squaredNorm();
  return Eigen::Vector2d(x[8], x[9]) + (1 + x[10] * t + x[11] * t * t) * rot(x[12] * t, v);
}

// Residuals in px (image scale `s`), plus the centre prior.
Eigen::VectorXd residuals(const Params& x, const std::vector<Eigen::Vector2d>& B,
                          const std::vector<Eigen::Vector2d>& Q, double s) {
  Eigen::VectorXd r(2 * B.size() + 2);
  for (size_t i = 0; i < B.size(); ++i) r.segment<2>(2 * i) = (model(x, B[i]) - Q[i]) * s;
  r[2 * B.size()] = kCentrePrior * x[8] * s;
  r[2 * B.size() + 1] = kCentrePrior * x[9] * s;
  return r;
}

// Small dense Levenberg-Marquardt, forward-difference Jacobian (13 parameters).
Params levenberg_marquardt(Params x, const std::vector<Eigen::Vector2d>& B,
                           const std::vector<Eigen::Vector2d>& Q, double s) {
  Eigen::VectorXd r = residuals(x, B, Q, s);
  double cost = r.squaredNorm(), mu = 1e-3;
  for (int it = 0; it < 100; ++it) {
    Eigen::MatrixXd J(r.size(), kParams);
    for (int k = 0; k < kParams; ++k) {
      Params xk = x;
      const double h = 1e-7 * std::max(1.0, std::abs(x[k]));
      xk[k] += h;
      J.col(k) = (residuals(xk, B, Q, s) - r) / h;
    }
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 12 && !improved; ++tries) {
      Eigen::MatrixXd Ad = A;
      for (int k = 0; k < kParams; ++k) Ad(k, k) += mu * (A(k, k) + 1e-12);
      const Params dx = Ad.ldlt().solve(-g);
      const Params xn = x + dx;
      const Eigen::VectorXd rn = residuals(xn, B, Q, s);
      const double cn = rn.squaredNorm();
      if (std::isfinite(cn) && cn < cost) {
        const double gain = cost - cn;
        x = xn;
        r = rn;
        cost = cn;
        mu = std::max(mu / 3, 1e-12);
        improved = true;
        if (gain < 1e-14 * (cost + 1e-30) || dx.norm() < 1e-13) return x;
      } else {
        mu *= 4;
      }
    }
    if (!improved) break;
  }
  return x;
}

}  // namespace

Eigen::Vector2d distort(const Distortion& d, const Eigen::Vector2d& p) {
  const Eigen::Vector2d c(d.cx, d.cy), v = p - c;
  const double t = v.squaredNorm() / (d.scale * d.scale);
  return c + (1 + d.k1 * t + d.k2 * t * t) * rot(d.s * t, v);
}

Eigen::Vector2d undistort(const Distortion& d, const Eigen::Vector2d& y) {
  Eigen::Vector2d p = y;
  for (int it = 0; it < 50; ++it) {
    const Eigen::Vector2d e = distort(d, p) - y;
    if (e.norm() < 1e-13 * std::max(1.0, d.scale)) break;
    p -= distort_jacobian(d, p).lu().solve(e);
  }
  return p;
}

DewarpResult fit_dewarp(const std::vector<Eigen::Vector2d>& board_xy,
                        const std::vector<Eigen::Vector2d>& image, int width, int height,
                        const DewarpOptions& opt) {
  DewarpResult res;
  const size_t n = std::min(board_xy.size(), image.size());
  res.n_points = int(n);
  const Frame fi{Eigen::Vector2d(0.5 * (width - 1), 0.5 * (height - 1)),
                 0.5 * std::min(width, height)};
  res.distortion.cx = fi.c0.x();
  res.distortion.cy = fi.c0.y();
  res.distortion.scale = fi.s;
  if (int(n) < opt.min_points) {
    res.reason = "dewarp refused: " + std::to_string(n) + " points, at least " +
                 std::to_string(opt.min_points) + " needed";
    return res;
  }
  // Coverage: radial distortion shows only away from the centre, and over a small patch
  // it trades off against the homography.
  double reach = 0;
  std::vector<cv::Point2f> pts;
  for (size_t i = 0; i < n; ++i) {
    reach = std::max(reach, fi.to(image[i]).norm());
    pts.emplace_back(float(image[i].x()), float(image[i].y()));
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(pts, hull);
  const double hull_fraction = cv::contourArea(hull) / (kPi * fi.s * fi.s);
  if (reach < opt.min_reach) {
    res.reason = "dewarp refused: the points reach only " + decimals(reach, 2) +
                 " of the field radius from the centre (need " + decimals(opt.min_reach, 2) + ")";
    return res;
  }
  if (hull_fraction < opt.min_hull_fraction) {
    res.reason = "dewarp refused: the points cover " + decimals(100 * hull_fraction, 0) + "%" +
                 " of the field (need " + decimals(100 * opt.min_hull_fraction, 0) + "%)";
    return res;
  }
  // Board frame.
  Eigen::Vector2d bm = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) bm += board_xy[i];
  bm /= double(n);
  double bs = 0;
  for (size_t i = 0; i < n; ++i) bs += (board_xy[i] - bm).norm();
  bs = std::max(bs / double(n), 1e-9);
  const Frame fb{bm, bs};
  std::vector<Eigen::Vector2d> B(n), Q(n);
  std::vector<cv::Point2d> cb(n), cq(n);
  for (size_t i = 0; i < n; ++i) {
    B[i] = fb.to(board_xy[i]);
    Q[i] = fi.to(image[i]);
    cb[i] = {B[i].x(), B[i].y()};
    cq[i] = {Q[i].x(), Q[i].y()};
  }
  const cv::Mat Hm = cv::findHomography(cb, cq, 0);
  if (Hm.empty() || std::abs(Hm.at<double>(2, 2)) < 1e-12) {
    res.reason = "dewarp refused: no homography fits the points (degenerate layout)";
    return res;
  }
  Params x = Params::Zero();
  for (int k = 0; k < 8; ++k) x[k] = Hm.at<double>(k / 3, k % 3) / Hm.at<double>(2, 2);
  double ss = 0;
  for (size_t i = 0; i < n; ++i) {
    Params h = x;
    ss += ((model(h, B[i]) - Q[i]) * fi.s).squaredNorm();
  }
  res.rms_before_px = std::sqrt(ss / double(n));
  // Fit, then leave out points far from the model and refit (3 passes at most).
  res.inlier.assign(n, true);
  for (int pass = 0; pass < 4; ++pass) {
    std::vector<Eigen::Vector2d> Bi, Qi;
    for (size_t i = 0; i < n; ++i)
      if (res.inlier[i]) {
        Bi.push_back(B[i]);
        Qi.push_back(Q[i]);
      }
    x = levenberg_marquardt(x, Bi, Qi, fi.s);
    bool changed = false;
    // Threshold: outlier_px, tightened to 4 robust sigmas of this fit (not below 0.2 px):
    // crossings biased by the field's dark edge should not bend the model.
    std::vector<double> es(n);
    for (size_t i = 0; i < n; ++i) es[i] = (model(x, B[i]) - Q[i]).norm() * fi.s;
    std::vector<double> sorted = es;
    std::nth_element(sorted.begin(), sorted.begin() + long(n / 2), sorted.end());
    const double limit = std::min(opt.outlier_px, std::max(0.2, 4 * 1.4826 * sorted[n / 2]));
    ss = 0;
    int k = 0;
    for (size_t i = 0; i < n; ++i) {
      const double e = es[i];
      const bool in = e <= limit;
      changed |= in != res.inlier[i];
      res.inlier[i] = in;
      if (in) {
        ss += e * e;
        ++k;
      }
    }
    res.n_inliers = k;
    res.rms_after_px = k ? std::sqrt(ss / k) : 0;
    if (!changed) break;
  }
  Distortion& D = res.distortion;
  D.cx = fi.c0.x() + x[8] * fi.s;
  D.cy = fi.c0.y() + x[9] * fi.s;
  D.k1 = x[10];
  D.k2 = x[11];
  D.s = x[12];
  // H: board mm -> undistorted px = Fi^-1 * Hn * Fb.
  Eigen::Matrix3d Hn, Ti = Eigen::Matrix3d::Identity(), Tb = Eigen::Matrix3d::Identity();
  Hn << x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], 1.0;
  Ti << fi.s, 0, fi.c0.x(), 0, fi.s, fi.c0.y(), 0, 0, 1;
  Tb << 1 / bs, 0, -bm.x() / bs, 0, 1 / bs, -bm.y() / bs, 0, 0, 1;
  res.H = Ti * Hn * Tb;
  // Guard after the fit: a fit that is poor, implausible or not invertible over the points
  // is refused, never applied.
  if (res.n_inliers < opt.min_points) {
    res.reason = "dewarp refused: only " + std::to_string(res.n_inliers) + " of " +
                 std::to_string(n) + " points fit the distortion model within " +
                 decimals(opt.outlier_px, 1) + " px";
    return res;
  }
  if (!(res.rms_after_px <= opt.max_rms_px)) {
    res.reason = "dewarp refused: the distortion fit leaves " + decimals(res.rms_after_px, 2) +
                 " px rms" +
                 " (limit " + decimals(opt.max_rms_px, 2) + " px)";
    return res;
  }
  if (!(std::abs(D.k1) < 0.5 && std::abs(D.k2) < 0.5 && std::abs(D.s) < 0.5 &&
        (Eigen::Vector2d(D.cx, D.cy) - fi.c0).norm() < 0.5 * fi.s)) {
    res.reason = "dewarp refused: implausible distortion (k1 " + significant(D.k1, 3) +
                 ", k2 " + significant(D.k2, 3) + ", s " + significant(D.s, 3) +
                 " rad, centre offset " +
                 decimals((Eigen::Vector2d(D.cx, D.cy) - fi.c0).norm(), 0) + " px)";
    return res;
  }
  res.undistorted.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d p = undistort(D, image[i]);
    const Eigen::Vector2d v = p - Eigen::Vector2d(D.cx, D.cy);
    const double t = v.squaredNorm() / (D.scale * D.scale);
    // dr_d/dr_u must stay positive out to the point, or D is not invertible there.
    if (!((distort(D, p) - image[i]).norm() < 1e-6) || !(1 + 3 * D.k1 * t + 5 * D.k2 * t * t > 0.2)) {
      res.reason = "dewarp refused: the fitted distortion cannot be inverted at point " +
                   std::to_string(i);
      res.undistorted.clear();
      return res;
    }
    res.undistorted[i] = p;
  }
  res.ok = true;
  return res;
}

}  // namespace carm::fit
