// Detection under background clutter and collimation (tools/xray_sim's --clutter and
// --collimate), against the renderer's truth: the board's points projected by tools/sim's
// P. Measured figures and the clutter limit are in docs/detection.md.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>

#include "board/board.hpp"
#include "crop_views.hpp"
#include "detect/detect.hpp"
#include "sim/sim.hpp"
#include "xray_sim/xray_sim.hpp"

using namespace carm::fit;
using carm::fit::test::centre_crop;

namespace {

// A returned point farther than this from the truth of its id counts as a wrong label.
constexpr double kWrongLabelPx = 0.5;
constexpr double kMaxRmsPx = 0.1;       // the brief's bound; measured 0.019 - 0.034 px below
constexpr double kMislabelPx = 2.0;     // farther than this: a wrong id, not an inaccurate one
constexpr int kSize = test::kCropSize;  // the centre crop

XrayOptions options(std::uint64_t seed) {
  return test::crop_options(seed);
}

struct Score {
  int n = 0, wrong = 0, outside = 0, mislabelled = 0;  // outside: behind the shutters
  double rms = 0, max = 0;
};

Score score(const ViewDetection& d, const Board& b, const Mat34& P, const XrayOptions& o) {
  Score s;
  double ss = 0;
  for (const DetectedPoint& p : d.points) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(project(P, b.points.at(p.id), &uv));
    const double e = std::hypot(p.u - uv.x(), p.v - uv.y());
    if (!in_open_field(o, uv.x(), uv.y(), 0.0)) ++s.outside;
    if (e > kMislabelPx) ++s.mislabelled;
    if (e > kWrongLabelPx) {
      ++s.wrong;
      continue;
    }
    ++s.n;
    ss += e * e;
    s.max = std::max(s.max, e);
  }
  if (s.n) s.rms = std::sqrt(ss / s.n);
  return s;
}

// Board points whose true projection is inside the crop (and the open field).
int visible(const Board& b, const Mat34& P, const XrayOptions& o) {
  int n = 0;
  for (const auto& [id, X] : b.points) {
    Eigen::Vector2d uv;
    if (project(P, X, &uv) && uv.x() >= 0 && uv.y() >= 0 && uv.x() <= kSize - 1 &&
        uv.y() <= kSize - 1 && in_open_field(o, uv.x(), uv.y(), 0.0))
      ++n;
  }
  return n;
}

}  // namespace

TEST(Render, CollimatorTransmission) {
  XrayOptions o = options(1);
  EXPECT_EQ(collimator_transmission(o, 0, 0), 1.0);  // off by default
  o.collimate = 0.8;
  const double c = 0.5 * (kSize - 1), edge = c + 0.4 * kSize;
  EXPECT_NEAR(collimator_transmission(o, c, c), 1.0, 1e-12);
  EXPECT_NEAR(collimator_transmission(o, 2, 2), XrayOptions::kCollimatorTransmission, 1e-12);
  EXPECT_NEAR(collimator_transmission(o, edge, c), 0.5 + 0.5 * 0.05, 1e-12);  // mid-penumbra
  EXPECT_NEAR(collimator_transmission(o, edge + 1.5, c), 0.05, 1e-12);
  // In a noise-free image the shuttered corner is 5 % of the open image's value there.
  o.photons = 0;
  const Mat34 P = centre_crop(default_carm().P(0, 0, 1000));
  const Board b = default_board();
  const cv::Mat shut = render_xray(b, P, o);
  o.collimate = 0;
  const cv::Mat open = render_xray(b, P, o);
  const cv::Rect corner(4, 4, 30, 30);
  EXPECT_NEAR(cv::mean(shut(corner))[0] / cv::mean(open(corner))[0], 0.05, 0.002);
  const cv::Rect centre(200, 200, 100, 100);
  EXPECT_EQ(cv::norm(shut(centre), open(centre), cv::NORM_INF), 0.0);
  // With noise too the open field is the uncollimated image, pixel for pixel (same stream).
  o.photons = 20000;
  const cv::Mat noisy_open = render_xray(b, P, o);
  o.collimate = 0.8;
  const cv::Rect field(60, 60, 392, 392);
  EXPECT_EQ(cv::norm(render_xray(b, P, o)(field), noisy_open(field), cv::NORM_INF), 0.0);
}

TEST(Render, ClutterIsSeededAndAttenuates) {
  const Board b = default_board();
  const Mat34 P = centre_crop(default_carm().P(10, 20, 1000));
  XrayOptions o = options(4);
  o.photons = 0;
  const cv::Mat clean = render_xray(b, P, o);
  o.clutter = 0.5;
  const cv::Mat a = render_xray(b, P, o), a2 = render_xray(b, P, o);
  EXPECT_EQ(cv::norm(a, a2, cv::NORM_INF), 0.0);
  o.seed = 5;
  EXPECT_GT(cv::norm(a, render_xray(b, P, o), cv::NORM_INF), 0.0);
  // Transmission ratio: the table alone takes at least exp(-0.25 A) everywhere; blobs
  // (<= A), table (<= 0.75 A) and bars (<= 2 A each, at most 3) bound it from below.
  cv::Mat ca, cc;
  a.convertTo(ca, CV_64F);
  clean.convertTo(cc, CV_64F);
  cv::Mat ratio = ca / cc;
  double lo, hi;
  cv::minMaxLoc(ratio, &lo, &hi);
  EXPECT_LE(hi, std::exp(-0.25 * 0.5) + 1e-3);
  EXPECT_GE(lo, std::exp(-(1 + 0.75 + 6) * 0.5) - 1e-3);
  // Smooth field (blobs + gradient) spans a good part of its range over the image.
  EXPECT_LT(lo / hi, std::exp(-0.5 * 0.5));
}

ViewDetection detect(const Board& b, const Mat34& P, const XrayOptions& o) {
  return detect_view(render_xray(b, P, o), b, DetectOptions());
}

void print(const char* what, const XrayOptions& o, double alpha, double beta,
           const ViewDetection& d, const Score& s, int vis) {
  if (!d.ok) {
    std::printf("%s clutter %.2f collimate %.2f view %.0f:%.0f: refused: %s\n", what, o.clutter,
                o.collimate, alpha, beta, d.reason.c_str());
    return;
  }
  std::printf(
      "%s clutter %.2f collimate %.2f view %.0f:%.0f: %d of %d, wrong %d (> 2 px %d), "
      "outside %d, rms %.4f, max %.3f px\n",
      what, o.clutter, o.collimate, alpha, beta, s.n, vis, s.wrong, s.mislabelled, s.outside, s.rms,
      s.max);
}

// (alpha, beta, clutter amplitude, with bars). Blobs and table only: measured rms 0.020 -
// 0.030 px at A = 0.1, 0.022 - 0.032 px at 0.25 and 0.026 - 0.035 px at 0.5, 0 wrong, at
// least 0.82 of the visible points. Straight high-contrast bars (catheters, table rails,
// 5 - 15 px wide, 2 A deep) on top: 0.62 - 0.79 of the visible points, rms 0.024 - 0.034
// px, 0 wrong. Over many seeds and steeper views see carm_bench_detect --clutter
// (docs/detection.md).
class DetectUnderClutter
    : public ::testing::TestWithParam<std::tuple<double, double, double, bool>> {};

TEST_P(DetectUnderClutter, NoWrongLabelsAndAccurate) {
  const auto [alpha, beta, amp, bars] = GetParam();
  const Board b = default_board();
  const Mat34 P = centre_crop(default_carm().P(alpha, beta, 1000));
  XrayOptions o = options(21);
  o.clutter = amp;
  o.clutter_bars = bars;
  const ViewDetection d = detect(b, P, o);
  const Score s = score(d, b, P, o);
  const int vis = visible(b, P, o);
  print(bars ? "bars" : "smooth", o, alpha, beta, d, s, vis);
  ASSERT_TRUE(d.ok) << d.reason;
  EXPECT_EQ(s.wrong, 0);
  EXPECT_LE(s.rms, kMaxRmsPx);
  EXPECT_GE(s.n, bars ? vis / 2 : vis * 3 / 4);  // the bars hide crossings next to them
}

INSTANTIATE_TEST_SUITE_P(
    Views, DetectUnderClutter,
    ::testing::Values(
        std::make_tuple(0.0, 0.0, 0.1, false), std::make_tuple(30.0, 20.0, 0.1, false),
        std::make_tuple(-20.0, -15.0, 0.1, false), std::make_tuple(0.0, 0.0, 0.25, false),
        std::make_tuple(30.0, 20.0, 0.25, false), std::make_tuple(-20.0, -15.0, 0.25, false),
        std::make_tuple(30.0, 20.0, 0.5, false), std::make_tuple(-20.0, -15.0, 0.5, false),
        std::make_tuple(0.0, 0.0, 0.1, true), std::make_tuple(30.0, 20.0, 0.1, true),
        std::make_tuple(-20.0, -15.0, 0.1, true), std::make_tuple(0.0, 0.0, 0.25, true),
        std::make_tuple(30.0, 20.0, 0.25, true), std::make_tuple(-20.0, -15.0, 0.25, true)));

// (alpha, beta, smooth clutter amplitude) under a 0.8 collimator.
class DetectUnderCollimation : public ::testing::TestWithParam<std::tuple<double, double, double>> {
};

TEST_P(DetectUnderCollimation, PointsBehindTheShuttersAreAbsent) {
  const auto [alpha, beta, amp] = GetParam();
  const Board b = default_board();
  const Mat34 P = centre_crop(default_carm().P(alpha, beta, 1000));
  XrayOptions o = options(31);
  o.collimate = 0.8;
  o.clutter = amp;
  o.clutter_bars = false;
  const ViewDetection d = detect(b, P, o);
  const Score s = score(d, b, P, o);
  const int vis = visible(b, P, o);
  print("collimated", o, alpha, beta, d, s, vis);
  ASSERT_TRUE(d.ok) << d.reason;
  EXPECT_EQ(s.wrong, 0);
  EXPECT_EQ(s.outside, 0);
  EXPECT_LE(s.rms, kMaxRmsPx);
  EXPECT_GE(s.n, vis * 8 / 10);  // measured >= 0.88 of the points in the open field
}

INSTANTIATE_TEST_SUITE_P(Views, DetectUnderCollimation,
                         ::testing::Values(std::make_tuple(0.0, 0.0, 0.0),
                                           std::make_tuple(30.0, 20.0, 0.0),
                                           std::make_tuple(-20.0, -15.0, 0.0),
                                           std::make_tuple(30.0, 20.0, 0.15)));
