// rtk_projection(): RTK's nine numbers for a carm camera. Against RTK itself: rtk_check.py;
// here the cases a C-arm trajectory rarely reaches: the out-of-plane gimbal lock, and the
// cameras that must be refused (skew, non-square pixels).
#include "carm_export/rtk_geometry.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using carm::exporter::nearest_square_pixel_camera;
using carm::exporter::rtk_projection;
using carm::exporter::RtkRepresentationError;

namespace {

constexpr int kW = 1024, kH = 768;
constexpr double kPitch = 0.3;

// Rodrigues: rotation by |w| about w.
void rotation(const double w[3], double R[3][3]) {
  const double th = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  const double k[3] = {w[0] / th, w[1] / th, w[2] / th};
  const double c = std::cos(th), s = std::sin(th);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R[i][j] = (1 - c) * k[i] * k[j] + (i == j ? c : 0);
  R[0][1] -= s * k[2]; R[0][2] += s * k[1];
  R[1][0] += s * k[2]; R[1][2] -= s * k[0];
  R[2][0] -= s * k[1]; R[2][1] += s * k[0];
}

// max relative entry difference of K [R | -R S] and pixel_from_rtk * M, both scaled so that
// the depth row has unit norm and points into the scene.
double camera_difference(const double K[3][3], const double R[3][3], const double S[3],
                         const double M[3][4]) {
  double P[3][4], Q[3][4];
  double t[3];
  for (int i = 0; i < 3; ++i) t[i] = -(R[i][0] * S[0] + R[i][1] * S[1] + R[i][2] * S[2]);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      P[i][j] = 0;
      for (int k = 0; k < 3; ++k) P[i][j] += K[i][k] * (j < 3 ? R[k][j] : t[k]);
    }
  // docs/export.md: u = x / p + (W - 1) / 2, v = -y / p + (H - 1) / 2
  const double A[3][3] = {{1 / kPitch, 0, 0.5 * (kW - 1)}, {0, -1 / kPitch, 0.5 * (kH - 1)}, {0, 0, 1}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) Q[i][j] = A[i][0] * M[0][j] + A[i][1] * M[1][j] + A[i][2] * M[2][j];
  const double np = std::sqrt(P[2][0] * P[2][0] + P[2][1] * P[2][1] + P[2][2] * P[2][2]);
  const double nq = std::sqrt(Q[2][0] * Q[2][0] + Q[2][1] * Q[2][1] + Q[2][2] * Q[2][2]);
  const double sign = (P[2][0] * Q[2][0] + P[2][1] * Q[2][1] + P[2][2] * Q[2][2]) > 0 ? 1 : -1;
  double worst = 0, big = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) big = std::fmax(big, std::abs(P[i][j] / np));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j)
      worst = std::fmax(worst, std::abs(P[i][j] / np - sign * Q[i][j] / nq) / big);
  return worst;
}

TEST(RtkGeometry, SquarePixelCamerasAreExactAtAnyOrientation) {
  const double K[3][3] = {{2500, 0, 530}, {0, 2500, 371}, {0, 0, 1}};
  const double S[3] = {12, -700, 35};
  // Generic orientations, and the camera axis along the world y axis (out-of-plane angle
  // +-90 deg, where ZXY angles lose one degree of freedom).
  const double ws[][3] = {{0.1, 0.2, 0.3}, {1.2, -0.4, 2.0}, {-2.5, 0.3, 0.1},
                          {1.5707963267948966, 0, 0}, {-1.5707963267948966, 0, 0},
                          {1.5707963267948966, 0.0, 1e-9}};
  for (const auto& w : ws) {
    double R[3][3];
    rotation(w, R);
    const auto g = rtk_projection(K, R, S, kW, kH, kPitch, "test");
    EXPECT_GT(g.sdd_mm, 0);
    EXPECT_NEAR(g.sdd_mm, 2500 * kPitch, 1e-9);
    EXPECT_LT(camera_difference(K, R, S, g.matrix), 1e-13) << "w = " << w[0] << " " << w[1];
  }
}

TEST(RtkGeometry, SkewAndNonSquarePixelsAreRefusedByName) {
  const double S[3] = {0, 0, -700};
  const double R[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const double skew[3][3] = {{2500, 0.5, 512}, {0, 2500, 384}, {0, 0, 1}};
  const double aspect[3][3] = {{2500, 0, 512}, {0, 2510, 384}, {0, 0, 1}};
  for (const auto* K : {skew, aspect}) {
    try {
      (void)rtk_projection(K, R, S, kW, kH, kPitch, "traj.txt:7");
      ADD_FAILURE() << "not refused";
    } catch (const RtkRepresentationError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("traj.txt:7"), std::string::npos) << m;
      EXPECT_NE(m.find("square pixels without skew"), std::string::npos) << m;
      EXPECT_NE(m.find("--square-pixels"), std::string::npos) << m;
    }
  }
}

// The move of pixel (u, v) when K is replaced by Kp with the pose kept: |Kp K^-1 x - x|,
// with K^-1 by Cramer's rule (not the solver's normalisation).
double move_px(const double K[3][3], const double Kp[3][3], double u, double v) {
  const double det = K[0][0] * K[1][1];
  const double Ki[3][3] = {
      {K[1][1] / det, -K[0][1] / det, (K[0][1] * K[1][2] - K[0][2] * K[1][1]) / det},
      {0, K[0][0] / det, -K[1][2] * K[0][0] / det},
      {0, 0, 1}};
  const double x[3] = {u, v, 1};
  double y[3], z[3];
  for (int i = 0; i < 3; ++i) y[i] = Ki[i][0] * x[0] + Ki[i][1] * x[1] + Ki[i][2] * x[2];
  for (int i = 0; i < 3; ++i) z[i] = Kp[i][0] * y[0] + Kp[i][1] * y[1] + Kp[i][2] * y[2];
  return std::hypot(z[0] / z[2] - u, z[1] / z[2] - v);
}

// Mean squared move over a dense pixel lattice (not the function's own 17 x 17).
double mean_sq_move(const double K[3][3], const double Kp[3][3]) {
  double ss = 0;
  int n = 0;
  for (int u = 0; u < kW; u += 8)
    for (int v = 0; v < kH; v += 8, ++n) ss += std::pow(move_px(K, Kp, u, v), 2);
  return ss / n;
}

TEST(RtkGeometry, NearestSquarePixelCameraIsTheLeastMoveAndReportsItsWorst) {
  // A flex-like camera (skew 0.8 px, fy/fx - 1 = -4e-4, principal point off centre).
  const double K[3][3] = {{2480, 0.8, 530}, {0, 2479, 371}, {0, 0, 1}};
  const auto c = nearest_square_pixel_camera(K, kW, kH);
  EXPECT_EQ(c.K[0][1], 0);
  EXPECT_EQ(c.K[1][0], 0);
  EXPECT_EQ(c.K[0][0], c.K[1][1]);
  // The worst move over a dense lattice is the reported corner value, never above it.
  double worst = 0;
  for (int u = 0; u < kW; u += 4)
    for (int v = 0; v < kH; v += 4) worst = std::max(worst, move_px(K, c.K, u, v));
  worst = std::max(worst, move_px(K, c.K, kW - 1, kH - 1));
  EXPECT_LE(worst, c.max_move_px + 1e-9);
  EXPECT_GE(worst, 0.98 * c.max_move_px);
  EXPECT_GT(c.max_move_px, 0.1);  // the skew alone moves a corner by ~0.8 * 384 / 2479 px
  EXPECT_LT(c.max_move_px, 1.0);
  // Least squares: any small change of f', u0' or v0' moves the image more on average.
  const double best = mean_sq_move(K, c.K);
  for (int which = 0; which < 3; ++which)
    for (double d : {-0.02, 0.02}) {
      double Kp[3][3];
      std::copy(&c.K[0][0], &c.K[0][0] + 9, &Kp[0][0]);
      if (which == 0)
        Kp[0][0] = Kp[1][1] = c.K[0][0] + d;
      else if (which == 1)
        Kp[0][2] += d;
      else
        Kp[1][2] += d;
      EXPECT_GT(mean_sq_move(K, Kp), best) << "parameter " << which << " step " << d;
    }
  // A square-pixel K is its own nearest camera.
  const double square[3][3] = {{2500, 0, 512}, {0, 2500, 384}, {0, 0, 1}};
  const auto same = nearest_square_pixel_camera(square, kW, kH);
  EXPECT_NEAR(same.K[0][0], 2500, 1e-9);
  EXPECT_NEAR(same.K[0][2], 512, 1e-9);
  EXPECT_NEAR(same.K[1][2], 384, 1e-9);
  EXPECT_LT(same.max_move_px, 1e-9);
}

}  // namespace
