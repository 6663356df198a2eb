// Dewarp from a dewarp-plate image: a 2-D polynomial map distorted px -> undistorted px,
// fitted to the labelled holes of a plate mounted on the detector, its degree chosen by
// k-fold cross-validation over the plate's points, then applied to the calibration image
// of the same position. docs/detection.md, "Dewarp plate", describes the model and guard.
//
// Model. With q the distorted image point and q^ = (q - c) / R (c the image centre, R half
// the smaller side), the undistorted point is
//   U(q) = q + sum_k w_k phi_k(q^),   phi_k = P_i(x^) P_j(y^), i + j <= degree
// (P_i Legendre polynomials: a well-conditioned basis on [-1, 1]^2), w_k in px, with the
// gauge U(c) = c and dU/dq(c) = I (the distortion is the identity to first order at the
// image centre, as the 5-term model of dewarp.hpp is at its own centre). The plate's holes
// undistort to an affine map of their plate coordinates (a plate parallel to the detector;
// a small tilt is carried by the polynomial). Both are linear in the unknowns, so the fit
// is one least-squares solve per degree (QR), the same design for u and v.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace carm::fit {

struct PolynomialDewarp {
  int degree = 0;                 // 0: the identity
  double cu = 0, cv = 0, R = 1;   // normalisation: image centre and half the smaller side, px
  Eigen::MatrixX2d weights;       // one row per basis term (basis order: plate_dewarp.cpp), px
  // The convex hull of the plate points the fit saw (distorted px): U is a polynomial and
  // is not to be trusted far outside it.
  std::vector<Eigen::Vector2d> hull;

  Eigen::Vector2d apply(const Eigen::Vector2d& distorted) const;
  // Inside the hull grown by margin_px (negative: shrunk).
  bool covers(const Eigen::Vector2d& distorted, double margin_px) const;
};

struct PlateDewarpOptions {
  int min_degree = 2, max_degree = 9;  // degrees tried by cross-validation
  int folds = 5;                       // k of the k-fold cross-validation
  std::uint64_t seed = 1;              // the folds' shuffle (recorded by the caller)
  int min_points = 60;                 // fewer labelled points: refused
  // The plate points' convex hull must cover at least this fraction of the field (the
  // circle of radius field_radius_fraction * min(W, H) / 2 about the image centre, clipped
  // to the image): the polynomial cannot be trusted where the plate did not reach.
  double min_field_fraction = 0.5;
  double field_radius_fraction = 0.96;
  // Refused when the CV residual exceeds max(max_cv_over_noise * the centres' noise,
  // min_cv_limit_px): the model cannot carry the distortion, or the labels are wrong.
  double max_cv_over_noise = 4;
  double min_cv_limit_px = 0.15;
  // Points farther than this many robust sigmas from the chosen fit are left out of the
  // final fit (blobs biased by a neighbour or the field's edge), never below 0.1 px.
  double outlier_sigmas = 5;
  // Throws std::invalid_argument naming the bad option.
  void validate() const;
};

struct PlateDewarpResult {
  bool ok = false;
  std::string reason;               // why refused ("" when ok)
  PolynomialDewarp dewarp;          // the chosen degree's fit on the inliers
  Eigen::Matrix<double, 2, 3> plate_to_undistorted = Eigen::Matrix<double, 2, 3>::Zero();  // affine
  std::vector<double> cv_rms_px;    // per degree min_degree.. max tried (held-out rms)
  double cv_rms_px_chosen = 0;      // the chosen degree's
  double fit_rms_px = 0;            // the final fit's residual at its inliers
  double affine_rms_px = 0;         // one affine map (no distortion): for comparison
  double field_fraction = 0;        // the plate points' coverage of the field
  int n_points = 0, n_inliers = 0;
  std::vector<bool> inlier;         // per input point
};

// plate_xy[i] (mm, the plate's own frame) was seen at image[i] (distorted px) in a
// width x height image; centre_sigma_px is the centres' estimated noise (the blob
// detector's quality figure; 0 = unknown: the CV limit is min_cv_limit_px).
PlateDewarpResult fit_plate_dewarp(const std::vector<Eigen::Vector2d>& plate_xy,
                                   const std::vector<Eigen::Vector2d>& image, int width,
                                   int height, double centre_sigma_px,
                                   const PlateDewarpOptions& opt = PlateDewarpOptions());

// The number of basis terms of a degree: (d + 1)(d + 2) / 2.
int plate_dewarp_terms(int degree);

}  // namespace carm::fit
