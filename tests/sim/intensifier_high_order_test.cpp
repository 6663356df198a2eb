// The renderer's realistic intensifier (tools/xray_sim/intensifier_high_order): its strength
// measured as the issue measured the real one, its inverse and its Jacobian.
#include "xray_sim/intensifier_high_order.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>

#include "board/dewarp_plate.hpp"
#include "detect/dewarp.hpp"
#include "xray_sim/dewarp_plate_render.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;

namespace {

constexpr int kSize = 1024;

struct View {
  double alpha, beta;
};
const View kViews[] = {{0, 0}, {30, 20}, {-40, -25}};

struct Strength {
  double homography_rms = 0, homography_max = 0, five_term_rms = 0;
};

// One homography and the 5-term model (dewarp.hpp) fitted to the undistorted -> image map
// of the plate's dense grid; residuals over every point.
Strength strength(const Intensifier& ii) {
  const std::vector<PlateHoleImage> holes =
      plate_hole_images(DewarpPlate(), PlateMount(), ii, kSize, kSize, 2.0);
  std::vector<cv::Point2d> src, dst;
  std::vector<Eigen::Vector2d> und, img;
  for (const PlateHoleImage& h : holes) {
    src.emplace_back(h.undistorted_px.x(), h.undistorted_px.y());
    dst.emplace_back(h.image_px.x(), h.image_px.y());
    und.push_back(h.undistorted_px);
    img.push_back(h.image_px);
  }
  Strength s;
  const cv::Mat Hm = cv::findHomography(src, dst, 0);
  std::vector<cv::Point2d> mapped;
  cv::perspectiveTransform(src, mapped, Hm);
  double ss = 0;
  for (size_t k = 0; k < src.size(); ++k) {
    const double e = std::hypot(mapped[k].x - dst[k].x, mapped[k].y - dst[k].y);
    ss += e * e;
    s.homography_max = std::max(s.homography_max, e);
  }
  s.homography_rms = std::sqrt(ss / double(src.size()));
  DewarpOptions o;
  o.outlier_px = 1e6;  // keep every point: the residual is what is measured
  o.max_rms_px = 1e6;
  const DewarpResult d = fit_dewarp(und, img, kSize, kSize, o);
  ss = 0;
  for (size_t k = 0; k < und.size(); ++k) {
    const Eigen::Vector3d h = d.H * Eigen::Vector3d(und[k].x(), und[k].y(), 1);
    ss += (distort(d.distortion, h.hnormalized()) - img[k]).squaredNorm();
  }
  s.five_term_rms = std::sqrt(ss / double(und.size()));
  return s;
}

}  // namespace

// The realistic distortion's strength, measured as the issue measured the real one: one
// homography leaves about 2 px rms (max about 6), the 5-term model about 0.5 px.
TEST(IntensifierHighOrder, StrengthMatchesARealIntensifier) {
  for (const View& v : kViews) {
    const Strength low = strength(intensifier_for_view(v.alpha, v.beta, kSize, kSize));
    const Strength real = strength(realistic_intensifier_for_view(v.alpha, v.beta, kSize, kSize));
    std::printf(
        "view (%g, %g): low-order only: homography %.2f rms / %.2f max, 5-term %.3f px; "
        "realistic: homography %.2f rms / %.2f max, 5-term %.3f px\n",
        v.alpha, v.beta, low.homography_rms, low.homography_max, low.five_term_rms,
        real.homography_rms, real.homography_max, real.five_term_rms);
    EXPECT_LT(low.five_term_rms, 0.01);  // the 5-term model is exact for its own distortion
    EXPECT_GT(real.homography_rms, 1.5);
    EXPECT_LT(real.homography_rms, 3.0);
    EXPECT_GT(real.homography_max, 4.0);
    EXPECT_LT(real.homography_max, 9.0);
    EXPECT_GT(real.five_term_rms, 0.35);
    EXPECT_LT(real.five_term_rms, 0.75);
  }
}

TEST(IntensifierHighOrder, InverseRoundTrips) {
  const Intensifier ii = realistic_intensifier_for_view(30, 20, kSize, kSize);
  for (double u = 40; u < kSize; u += 97)
    for (double v = 40; v < kSize; v += 89) {
      const Eigen::Vector2d p(u, v);
      EXPECT_LT((intensifier_undistort(ii, intensifier_distort(ii, p)) - p).norm(), 1e-8);
    }
}

TEST(IntensifierHighOrder, JacobianMatchesFiniteDifferences) {
  const HighOrderDistortion h = high_order_for_view(-40, -25, kSize, kSize);
  const Eigen::Vector2d y(300, 700);
  const double e = 1e-4;
  Eigen::Matrix2d fd;
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d d = Eigen::Vector2d::Zero();
    d[k] = e;
    fd.col(k) = (high_order_displacement(h, y + d) - high_order_displacement(h, y - d)) / (2 * e);
  }
  EXPECT_LT((fd - high_order_jacobian(h, y)).norm(), 1e-8);
}
