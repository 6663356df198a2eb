#include "detect/plate_dewarp.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "util/decimals.hpp"

namespace carm::fit {

namespace {

// Legendre P_0..P_d and their derivatives at x.
void legendre(double x, int d, double* p, double* dp) {
  p[0] = 1, dp[0] = 0;
  if (d >= 1) p[1] = x, dp[1] = 1;
  for (int n = 1; n < d; ++n) {
    p[n + 1] = ((2 * n + 1) * x * p[n] - n * p[n - 1]) / (n + 1);
    dp[n + 1] = dp[n - 1] + (2 * n + 1) * p[n];
  }
}

// The basis row phi_k(x, y), terms by total degree t = 0..d, then x's degree from t down.
void basis_row(double x, double y, int d, double* row, double* dx = nullptr,
               double* dy = nullptr) {
  double px[16], dpx[16], py[16], dpy[16];
  legendre(x, d, px, dpx);
  legendre(y, d, py, dpy);
  int k = 0;
  for (int t = 0; t <= d; ++t)
    for (int i = t; i >= 0; --i, ++k) {
      row[k] = px[i] * py[t - i];
      if (dx) dx[k] = dpx[i] * py[t - i];
      if (dy) dy[k] = px[i] * dpy[t - i];
    }
}

// Weights that satisfy the gauge (no value and no slope at the centre): w = N z, N an
// orthonormal basis of the null space of the 3 constraint rows.
Eigen::MatrixXd gauge_null_space(int d) {
  const int K = plate_dewarp_terms(d);
  Eigen::MatrixXd C(K, 3);
  basis_row(0, 0, d, C.col(0).data(), C.col(1).data(), C.col(2).data());
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(C);
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(K, K);
  return Q.rightCols(K - 3);
}

// Points in the fit's normalised frames: image (q - c) / R, plate about its mean in units
// of its spread.
struct Problem {
  std::vector<Eigen::Vector2d> q, x;
};

// The design row of point i for degree d: [phi(q) N, -x, -y, -1].
struct Fit {
  int d = 1;
  Eigen::MatrixXd N;        // K x (K - 3)
  Eigen::MatrixX2d z;       // (K - 3 + 3) x 2: null-space coefficients, then the affine
  bool ok = false;
};

Eigen::RowVectorXd design_row(const Fit& f, const Eigen::Vector2d& q, const Eigen::Vector2d& x) {
  const int K = plate_dewarp_terms(f.d), m = int(f.N.cols());
  Eigen::RowVectorXd r(m + 3);
  if (m > 0) {
    Eigen::RowVectorXd phi(K);
    basis_row(q.x(), q.y(), f.d, phi.data());
    r.head(m) = phi * f.N;
  }
  r.tail(3) << -x.x(), -x.y(), -1.0;
  return r;
}

Fit solve(const Problem& p, const std::vector<int>& use, int d, const Eigen::MatrixXd& N) {
  Fit f;
  f.d = d;
  f.N = N;
  const int m = int(N.cols()) + 3;
  if (int(use.size()) < 3 * m) return f;
  Eigen::MatrixXd A(use.size(), m);
  Eigen::MatrixX2d b(use.size(), 2);
  for (size_t r = 0; r < use.size(); ++r) {
    A.row(r) = design_row(f, p.q[use[r]], p.x[use[r]]);
    b.row(r) = -p.q[use[r]].transpose();
  }
  f.z = A.colPivHouseholderQr().solve(b);
  f.ok = f.z.allFinite();
  return f;
}

// Undistorted minus affine(plate), normalised units.
Eigen::Vector2d residual(const Fit& f, const Problem& p, int i) {
  return (design_row(f, p.q[i], p.x[i]) * f.z).transpose() + p.q[i];
}

// Deterministic shuffle (SplitMix64 + Fisher-Yates): the same folds on every platform.
std::vector<int> shuffled(int n, std::uint64_t seed) {
  std::vector<int> idx(n);
  for (int i = 0; i < n; ++i) idx[i] = i;
  std::uint64_t s = seed * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull;
  for (int i = n - 1; i > 0; --i) {
    s += 0x9e3779b97f4a7c15ull;
    std::uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    std::swap(idx[i], idx[int(z % std::uint64_t(i + 1))]);
  }
  return idx;
}

double rms_of(const Fit& f, const Problem& p, const std::vector<int>& use, double R) {
  double ss = 0;
  for (int i : use) ss += residual(f, p, i).squaredNorm();
  return use.empty() ? 0 : R * std::sqrt(ss / double(use.size()));
}

// Held-out rms of degree d over k folds of `use` (order: the shuffled one).
double cross_validate(const Problem& p, const std::vector<int>& use, int d, int k, double R) {
  const Eigen::MatrixXd N = gauge_null_space(d);
  double ss = 0;
  size_t n = 0;
  for (int fold = 0; fold < k; ++fold) {
    std::vector<int> train, test;
    for (size_t r = 0; r < use.size(); ++r) (int(r % size_t(k)) == fold ? test : train).push_back(use[r]);
    const Fit f = solve(p, train, d, N);
    if (!f.ok) return -1;
    for (int i : test) ss += residual(f, p, i).squaredNorm();
    n += test.size();
  }
  return R * std::sqrt(ss / double(std::max<size_t>(n, 1)));
}

}  // namespace

int plate_dewarp_terms(int degree) { return (degree + 1) * (degree + 2) / 2; }

void PlateDewarpOptions::validate() const {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("plate dewarp option " + what);
  };
  if (min_degree < 2 || max_degree > 12 || min_degree > max_degree)
    bad("degrees: need 2 <= min_degree <= max_degree <= 12");
  if (folds < 2 || folds > 20) bad("folds must be 2..20");
  if (min_points < 10) bad("min_points must be >= 10");
  if (!(min_field_fraction >= 0 && min_field_fraction <= 1)) bad("min_field_fraction must be 0..1");
  if (!(field_radius_fraction > 0 && field_radius_fraction <= 1.5))
    bad("field_radius_fraction must be in (0, 1.5]");
  if (!(max_cv_over_noise > 0) || !(min_cv_limit_px > 0)) bad("CV limits must be > 0");
  if (!(outlier_sigmas >= 2)) bad("outlier_sigmas must be >= 2");
}

Eigen::Vector2d PolynomialDewarp::apply(const Eigen::Vector2d& q) const {
  if (degree < 2) return q;
  const int K = plate_dewarp_terms(degree);
  Eigen::RowVectorXd phi(K);
  basis_row((q.x() - cu) / R, (q.y() - cv) / R, degree, phi.data());
  return q + (phi * weights).transpose();
}

bool PolynomialDewarp::covers(const Eigen::Vector2d& q, double margin_px) const {
  if (hull.size() < 3) return false;
  std::vector<cv::Point2f> h;
  for (const Eigen::Vector2d& p : hull) h.emplace_back(float(p.x()), float(p.y()));
  return cv::pointPolygonTest(h, cv::Point2f(float(q.x()), float(q.y())), true) >= -margin_px;
}

PlateDewarpResult fit_plate_dewarp(const std::vector<Eigen::Vector2d>& plate_xy,
                                   const std::vector<Eigen::Vector2d>& image, int width,
                                   int height, double centre_sigma_px,
                                   const PlateDewarpOptions& opt) {
  opt.validate();
  PlateDewarpResult res;
  const int n = int(std::min(plate_xy.size(), image.size()));
  res.n_points = n;
  PolynomialDewarp& U = res.dewarp;
  U.cu = 0.5 * (width - 1);
  U.cv = 0.5 * (height - 1);
  U.R = 0.5 * std::min(width, height);
  if (n < opt.min_points) {
    res.reason = "plate dewarp refused: " + std::to_string(n) + " labelled plate points, at least " +
                 std::to_string(opt.min_points) + " needed";
    return res;
  }
  // Coverage of the field, on a sample grid: the polynomial is trusted only where the
  // plate reached.
  std::vector<cv::Point2f> pts, hull;
  for (int i = 0; i < n; ++i) pts.emplace_back(float(image[i].x()), float(image[i].y()));
  cv::convexHull(pts, hull);
  for (const cv::Point2f& h : hull) U.hull.emplace_back(h.x, h.y);
  {
    const double rf = opt.field_radius_fraction * U.R;
    int in_field = 0, covered = 0;
    constexpr int kSamples = 160;
    for (int a = 0; a < kSamples; ++a)
      for (int b = 0; b < kSamples; ++b) {
        const double u = (b + 0.5) * width / kSamples - 0.5, v = (a + 0.5) * height / kSamples - 0.5;
        if (std::hypot(u - U.cu, v - U.cv) > rf) continue;
        ++in_field;
        covered += cv::pointPolygonTest(hull, cv::Point2f(float(u), float(v)), false) >= 0;
      }
    res.field_fraction = in_field ? double(covered) / in_field : 0;
  }
  if (res.field_fraction < opt.min_field_fraction) {
    res.reason = "plate dewarp refused: the plate points cover " +
                 decimals(100 * res.field_fraction, 0) + " % of the field (need " +
                 decimals(100 * opt.min_field_fraction, 0) +
                 " %): the distortion cannot be known where the plate is not seen";
    return res;
  }
  Problem p;
  Eigen::Vector2d xm = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) xm += plate_xy[i];
  xm /= n;
  double xs = 0;
  for (int i = 0; i < n; ++i) xs += (plate_xy[i] - xm).norm();
  xs = std::max(xs / n, 1e-9);
  for (int i = 0; i < n; ++i) {
    p.q.push_back((image[i] - Eigen::Vector2d(U.cu, U.cv)) / U.R);
    p.x.push_back((plate_xy[i] - xm) / xs);
  }
  const std::vector<int> all = shuffled(n, opt.seed);
  // Baseline: one affine map and no distortion (degree 1 is the gauge's identity).
  res.affine_rms_px = rms_of(solve(p, all, 1, Eigen::MatrixXd(3, 0)), p, all, U.R);
  // Outliers first, against a provisional fit of moderate degree, so that neither the CV
  // nor the final fit sees them.
  std::vector<int> use = all;
  res.inlier.assign(n, true);
  for (int pass = 0; pass < 2; ++pass) {
    const int d0 = std::min(opt.max_degree, 6);
    const Fit f = solve(p, use, d0, gauge_null_space(d0));
    if (!f.ok) break;
    std::vector<double> e(n);
    for (int i = 0; i < n; ++i) e[i] = U.R * residual(f, p, i).norm();
    std::vector<double> eu;
    for (int i : use) eu.push_back(e[i]);
    std::nth_element(eu.begin(), eu.begin() + long(eu.size() / 2), eu.end());
    // The median of a 2-D Gaussian residual's length is 1.177 sigma.
    const double limit = std::max(0.1, opt.outlier_sigmas * eu[eu.size() / 2] / 1.1774);
    use.clear();
    for (int i : all) {
      res.inlier[i] = e[i] <= limit;
      if (res.inlier[i]) use.push_back(i);
    }
  }
  res.n_inliers = int(use.size());
  // Degree by k-fold CV: the smallest whose held-out rms is within 2 % of the best (a
  // higher degree that gains less is fitting the noise).
  int best = -1;
  double best_cv = 0;
  for (int d = opt.min_degree; d <= opt.max_degree; ++d) {
    const int unknowns = plate_dewarp_terms(d);
    if (res.n_inliers * (opt.folds - 1) / opt.folds < 3 * unknowns) break;
    const double cv = cross_validate(p, use, d, opt.folds, U.R);
    if (cv < 0) break;
    res.cv_rms_px.push_back(cv);
    if (best < 0 || cv < best_cv) best = d, best_cv = cv;
  }
  if (best < 0) {
    res.reason = "plate dewarp refused: " + std::to_string(res.n_inliers) +
                 " inlier points cannot support even a degree-" + std::to_string(opt.min_degree) +
                 " fit with " + std::to_string(opt.folds) + "-fold cross-validation";
    return res;
  }
  int chosen = best;
  for (int d = opt.min_degree; d < best; ++d)
    if (res.cv_rms_px[d - opt.min_degree] <= 1.02 * best_cv) {
      chosen = d;
      break;
    }
  res.cv_rms_px_chosen = res.cv_rms_px[chosen - opt.min_degree];
  const Fit f = solve(p, use, chosen, gauge_null_space(chosen));
  res.fit_rms_px = rms_of(f, p, use, U.R);
  U.degree = chosen;
  const int m = int(f.N.cols());
  U.weights = U.R * (f.N * f.z.topRows(m));
  // The affine map plate mm -> undistorted px: U(q) = A x^ + t in normalised units.
  const Eigen::Matrix2d A = f.z.block(m, 0, 2, 2).transpose();
  const Eigen::Vector2d t = f.z.row(m + 2).transpose();
  res.plate_to_undistorted.leftCols<2>() = U.R * A / xs;
  res.plate_to_undistorted.col(2) =
      Eigen::Vector2d(U.cu, U.cv) + U.R * (t - A * xm / xs);
  const double limit = std::max(opt.max_cv_over_noise * centre_sigma_px, opt.min_cv_limit_px);
  if (!(res.cv_rms_px_chosen <= limit)) {
    res.reason = "plate dewarp refused: the cross-validated residual is " +
                 decimals(res.cv_rms_px_chosen, 3) + " px at degree " +
                 std::to_string(chosen) + ", above " + decimals(limit, 3) +
                 " px (" + decimals(opt.max_cv_over_noise, 1) +
                 " x the centres' noise, or the floor): the plate's labels or centres are " +
                 "wrong, or the distortion is not smooth";
    return res;
  }
  res.ok = true;
  return res;
}

}  // namespace carm::fit
