// Dewarp against truth it did not produce: images rendered by tools/xray_sim through an
// image-intensifier distortion (its own parameters, its own inverse) of tools/sim's true
// projections; the detected-and-dewarped points are compared with those true projections.
#include "detect/dewarp.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "board/board.hpp"
#include "detect/detect.hpp"
#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;

namespace {

// Measured (docs/detection.md): mean error 0.03 - 0.06 px after the dewarp, 1.9 - 3.8 px
// without it in this 512 px crop; the tolerances leave room for noise and orientation.
constexpr double kMaxMeanErrorPx = 0.1;
constexpr double kMinUncorrectedMeanPx = 1.0;
constexpr int kSize = 512;  // the centre 512 x 512 of the 1024 x 1024 detector, full resolution

// P of the centre crop: pixel (u, v) of the full detector is (u - 256, v - 256) here.
Mat34 centre_crop(const Mat34& P) {
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = T(1, 2) = -256;
  return T * P;
}

struct Errors {
  int n = 0;
  double mean = 0, max = 0;
};

Errors errors(const ViewDetection& d, const Board& b, const Mat34& P) {
  Errors e;
  for (const DetectedPoint& p : d.points) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(project(P, b.points.at(p.id), &uv));
    const double r = std::hypot(p.u - uv.x(), p.v - uv.y());
    e.mean += r;
    e.max = std::max(e.max, r);
    ++e.n;
  }
  if (e.n) e.mean /= e.n;
  return e;
}

cv::Mat render(const Board& b, const Mat34& P, const Intensifier& ii, std::uint64_t seed) {
  XrayOptions o;
  o.width = o.height = kSize;
  o.supersample = 2;
  o.seed = seed;
  o.intensifier = ii;
  return render_xray(b, P, o);
}

DetectOptions with_dewarp() {
  DetectOptions o;
  o.dewarp = true;
  return o;
}

}  // namespace

TEST(Distortion, ForwardAndInverseRoundTripTo1e9Px) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    Distortion d;
    d.scale = 512;
    d.cx = 511.5 + 10 * U(rng);
    d.cy = 511.5 + 10 * U(rng);
    d.k1 = 0.06 * U(rng);
    d.k2 = 0.01 * U(rng);
    d.s = 0.05 * U(rng);
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector2d p(511.5 + 480 * U(rng), 511.5 + 480 * U(rng));
      EXPECT_LT((undistort(d, distort(d, p)) - p).norm(), 1e-9);
      EXPECT_LT((distort(d, undistort(d, p)) - p).norm(), 1e-9);
    }
  }
}

TEST(Distortion, MatchesTheRenderersModel) {
  // Two implementations of the documented D (fitter/detect and tools/xray_sim).
  const Intensifier ii = intensifier_for_view(30, -20, 1024, 1024);
  Distortion d;
  d.cx = ii.cx;
  d.cy = ii.cy;
  d.k1 = ii.k1;
  d.k2 = ii.k2;
  d.s = ii.s;
  d.scale = ii.scale;
  for (double u = 20; u < 1024; u += 97)
    for (double v = 15; v < 1024; v += 89) {
      const Eigen::Vector2d p(u, v);
      EXPECT_LT((distort(d, p) - intensifier_distort(ii, p)).norm(), 1e-9);
      EXPECT_LT((undistort(d, p) - intensifier_undistort(ii, p)).norm(), 1e-9);
    }
}

class DewarpViews : public ::testing::TestWithParam<std::pair<double, double>> {};

TEST_P(DewarpViews, RecoversTheTrueProjections) {
  const auto [alpha, beta] = GetParam();
  const Board b = default_board();
  const Mat34 P = centre_crop(default_carm().P(alpha, beta, 1000));
  const Intensifier ii = intensifier_for_view(alpha, beta, kSize, kSize);
  const cv::Mat img = render(b, P, ii, 21);
  // Without the dewarp: the points sit where the distortion put them, px away.
  const ViewDetection raw = detect_view(img, b, DetectOptions());
  if (raw.ok) {
    const Errors e = errors(raw, b, P);
    EXPECT_GT(e.mean, kMinUncorrectedMeanPx) << "without dewarp, " << e.n << " points";
    std::printf("alpha %g beta %g: without dewarp %d points, mean error %.3f px, max %.3f px\n",
                alpha, beta, e.n, e.mean, e.max);
  }
  const ViewDetection d = detect_view(img, b, with_dewarp());
  ASSERT_TRUE(d.ok) << d.reason;
  const Errors e = errors(d, b, P);
  EXPECT_GE(e.n, 80);
  EXPECT_LE(e.mean, kMaxMeanErrorPx) << "max " << e.max;
  EXPECT_LE(e.max, 0.5);
  // The fitted D is the renderer's (in this crop's pixels).
  const Distortion& D = d.dewarp.distortion;
  EXPECT_NEAR(D.k1, ii.k1, 0.004);
  EXPECT_NEAR(D.s, ii.s, 0.004);
  EXPECT_NEAR(D.cx, ii.cx, 2.0);
  EXPECT_NEAR(D.cy, ii.cy, 2.0);
  EXPECT_GT(d.dewarp.rms_before_px, 0.5);
  EXPECT_LT(d.dewarp.rms_after_px, 0.05);
  std::printf("alpha %g beta %g: dewarped %d points, mean error %.3f px, max %.3f px; "
              "k1 %.4f (true %.4f), s %.4f (true %.4f), rms %.3f -> %.3f px\n",
              alpha, beta, e.n, e.mean, e.max, D.k1, ii.k1, D.s, ii.s, d.dewarp.rms_before_px,
              d.dewarp.rms_after_px);
}

INSTANTIATE_TEST_SUITE_P(Orientations, DewarpViews,
                         ::testing::Values(std::make_pair(0.0, 0.0), std::make_pair(35.0, 25.0),
                                           std::make_pair(-40.0, -30.0)));

TEST(Dewarp, FlatPanelImageGivesNearIdentity) {
  const Board b = default_board();
  const Mat34 P = centre_crop(default_carm().P(20, -10, 1000));
  const cv::Mat img = render(b, P, Intensifier(), 22);
  const ViewDetection d = detect_view(img, b, with_dewarp());
  ASSERT_TRUE(d.ok) << d.reason;
  EXPECT_LT(std::abs(d.dewarp.distortion.k1), 0.002);
  EXPECT_LT(std::abs(d.dewarp.distortion.s), 0.002);
  EXPECT_LE(errors(d, b, P).mean, kMaxMeanErrorPx);
}

TEST(Dewarp, TooFewPointsOrTooSmallAPatchIsRefused) {
  // Exact synthetic points: an ideal distortion, so only the guard can refuse.
  Distortion truth;
  truth.cx = 260;
  truth.cy = 250;
  truth.k1 = 0.04;
  truth.s = 0.01;
  truth.scale = 256;
  const Eigen::Matrix3d H = (Eigen::Matrix3d() << 2.1, 0.1, 255, -0.05, 2.0, 256, 1e-5, 2e-5, 1)
                                .finished();
  auto view = [&](int from, int to, double pitch, std::vector<Eigen::Vector2d>* bxy,
                  std::vector<Eigen::Vector2d>* im) {
    for (int i = from; i <= to; ++i)
      for (int j = from; j <= to; ++j) {
        const Eigen::Vector3d h = H * Eigen::Vector3d(i * pitch, j * pitch, 1);
        bxy->emplace_back(i * pitch, j * pitch);
        im->push_back(distort(truth, h.hnormalized()));
      }
  };
  std::vector<Eigen::Vector2d> bxy, im;
  view(-2, 2, 10, &bxy, &im);  // 25 points
  DewarpResult r = fit_dewarp(bxy, im, 512, 512);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("25 points"), std::string::npos) << r.reason;
  bxy.clear();
  im.clear();
  view(-4, 4, 3, &bxy, &im);  // 81 points in a 50 px patch
  r = fit_dewarp(bxy, im, 512, 512);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("dewarp refused"), std::string::npos) << r.reason;
  // The same layout, spread over the field: accepted and exact.
  bxy.clear();
  im.clear();
  view(-5, 5, 10, &bxy, &im);
  r = fit_dewarp(bxy, im, 512, 512);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.distortion.k1, truth.k1, 1e-6);
  EXPECT_NEAR(r.distortion.s, truth.s, 1e-6);
  // Exact data: only the weak centre prior (dewarp.cpp) keeps the fit off zero residual.
  EXPECT_LT(r.rms_after_px, 1e-4);
  for (size_t i = 0; i < im.size(); ++i)
    EXPECT_LT((r.undistorted[i] - (H * Eigen::Vector3d(bxy[i].x(), bxy[i].y(), 1)).hnormalized())
                  .norm(),
              1e-3);
}

TEST(Dewarp, SmallCropOfAnIntensifierViewIsRefusedWithAReason) {
  const Board b = default_board();
  const Mat34 P = centre_crop(default_carm().P(0, 0, 1000));
  const cv::Mat img = render(b, P, intensifier_for_view(0, 0, kSize, kSize), 23);
  // About 6 x 6 cells: labelled without the dewarp, too small a patch for it.
  const cv::Mat crop = img(cv::Rect(180, 180, 160, 160)).clone();
  const ViewDetection plain = detect_view(crop, b, DetectOptions());
  const ViewDetection d = detect_view(crop, b, with_dewarp());
  EXPECT_FALSE(d.ok);
  EXPECT_TRUE(d.points.empty());
  if (plain.ok) { EXPECT_NE(d.reason.find("dewarp refused"), std::string::npos) << d.reason; }
  EXPECT_FALSE(d.reason.empty());
}

TEST(Render, IntensifierFieldIsDarkOutsideItsCircle) {
  const Board b = default_board();
  const Mat34 P = centre_crop(default_carm().P(0, 0, 1000));
  XrayOptions o;
  o.width = o.height = 96;  // a small image with its own field (radius 46 px)
  o.supersample = 1;
  o.photons = 0;
  o.intensifier = intensifier_for_view(0, 0, 96, 96);
  const cv::Mat img = render_xray(b, P, o);
  const double top = 0.9 * 16383;
  // (0, 0) is 67 px from the centre, beyond the field: 3 % signal.
  EXPECT_NEAR(img.at<std::uint16_t>(0, 0) / top, 0.03, 0.002);
  EXPECT_NEAR(img.at<std::uint16_t>(95, 10) / top, 0.03, 0.002);
  // Inside: at least the substrate's transmission somewhere near the centre (> 50 %).
  double lo, hi;
  cv::minMaxLoc(img(cv::Rect(40, 40, 16, 16)), &lo, &hi);
  EXPECT_GT(hi / top, 0.5);
}
